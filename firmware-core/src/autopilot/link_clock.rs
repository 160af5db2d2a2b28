//! The link clock, the one owner of "link time": ground stations pace HEARTBEATs, offboard
//! setpoints and mission-transfer retries by the wall clock, so the timeouts that watch them run
//! on simulated time divided by the speedup (see [`super::BootConfig::speedup`]). Everything else
//! is simulated time.

/// Link time, integrated from simulated time so a changed speedup never makes it jump.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct LinkClock {
    /// Simulated seconds per wall-clock second (finite, positive).
    speedup: f32,
    /// Link time [us].
    clock_us: f64,
    /// Simulated time the clock was last advanced to [us].
    last_sim_us: u64,
}

impl LinkClock {
    /// Link time 0 at simulated time 0; a speedup that is not finite and positive is 1.
    pub(super) fn new(speedup: f32) -> Self {
        Self {
            speedup: if speedup.is_finite() && speedup > 0.0 {
                speedup
            } else {
                1.0
            },
            clock_us: 0.0,
            last_sim_us: 0,
        }
    }

    /// Advance to simulated time `sim_us` (never backwards); the link time then [us].
    pub(super) fn advance(&mut self, sim_us: u64) -> u64 {
        if sim_us > self.last_sim_us {
            let s = self.speedup as f64;
            let s = if s.is_nan() || s <= 0.0 { 1.0 } else { s };
            self.clock_us += (sim_us - self.last_sim_us) as f64 / s;
            self.last_sim_us = sim_us;
        }
        self.now_us()
    }

    /// Link time as last advanced [us].
    pub(super) fn now_us(&self) -> u64 {
        self.clock_us as u64
    }

    /// Change the ratio from simulated time `sim_us` on (the time before it counts at the old
    /// ratio). Non-finite or non-positive values are ignored.
    pub(super) fn set_speedup(&mut self, sim_us: u64, speedup: f32) {
        self.advance(sim_us);
        if speedup.is_finite() && speedup > 0.0 {
            self.speedup = speedup;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_speedup_four_link_time_runs_at_a_quarter() {
        // GIVEN a clock at 4x
        let mut c = LinkClock::new(4.0);
        // WHEN 8 s of simulated time pass
        // THEN 2 s of link time passed
        assert_eq!(c.advance(8_000_000), 2_000_000);
    }

    #[test]
    fn test_running_clock_speedup_change_never_jumps() {
        // GIVEN a real-time clock at 1 s
        let mut c = LinkClock::new(1.0);
        c.advance(1_000_000);
        // WHEN the speedup becomes 10 at 3 s (2 s of it still at 1x)
        c.set_speedup(3_000_000, 10.0);
        assert_eq!(c.now_us(), 3_000_000);
        // THEN the next 10 s of simulated time are 1 s of link time
        assert_eq!(c.advance(13_000_000), 4_000_000);
        // AND bad values are ignored
        c.set_speedup(13_000_000, f32::NAN);
        c.set_speedup(13_000_000, 0.0);
        assert_eq!(c.advance(23_000_000), 5_000_000);
    }

    #[test]
    fn test_running_clock_time_going_back_holds() {
        // GIVEN a clock at 5 s
        let mut c = LinkClock::new(f32::INFINITY);
        assert_eq!(c.advance(5_000_000), 5_000_000, "bad speedup: real time");
        // WHEN simulated time goes back
        // THEN link time stays
        assert_eq!(c.advance(1_000), 5_000_000);
        assert_eq!(c.advance(6_000_000), 6_000_000);
    }
}
