//! Link time: ground stations pace HEARTBEATs, offboard setpoints and mission-transfer retries
//! by the wall clock, so the timeouts that watch them run on simulated time divided by the
//! speedup (see [`super::BootConfig::speedup`]). Everything else is simulated time.

use super::Autopilot;

impl Autopilot {
    /// Advance the link clock to simulated time `now_us` (never backwards).
    pub(super) fn advance_link_clock(&mut self, now_us: u64) {
        if now_us > self.link_last_sim_us {
            let s = self.speedup as f64;
            let s = if s.is_nan() || s <= 0.0 { 1.0 } else { s };
            self.link_clock_us += (now_us - self.link_last_sim_us) as f64 / s;
            self.link_last_sim_us = now_us;
        }
    }

    /// Link time [us]: simulated time divided by the speedup (see [`BootConfig::speedup`]),
    /// integrated so a changed speedup never makes it jump.
    pub(super) fn link_us(&mut self, now_us: u64) -> u64 {
        self.advance_link_clock(now_us);
        self.link_clock_us as u64
    }

    /// Change the ratio of simulated to wall-clock time (the host may pass the measured ratio
    /// when it runs as fast as it can). Non-finite or non-positive values are ignored.
    pub fn set_speedup(&mut self, speedup: f32) {
        let now = self.now_us;
        self.advance_link_clock(now);
        if speedup.is_finite() && speedup > 0.0 {
            self.speedup = speedup;
        }
    }
}
