//! Simulated time and wall-clock pacing, kept apart: [`SimClock`] advances by a fixed step in one
//! place and is all the flight computation ever sees; a [`Pacer`] only decides how long the loop
//! sleeps between steps, so `--speedup` cannot change what is computed. The [`LinkClock`] is the
//! clock ground stations live in, which the firmware times its link protocols by (link loss,
//! offboard setpoint loss, transfer timeouts): the wall clock, at any speedup.

use std::time::{Duration, Instant};

/// Simulated time since boot, counted in whole steps of a fixed length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimClock {
    steps: u64,
    dt_us: u64,
}

/// Why a step length is unusable.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ClockError {
    /// Not a positive whole number of microseconds.
    #[error("integration step {0} s is not a positive whole number of microseconds")]
    BadStep(f64),
}

impl SimClock {
    /// A clock at t = 0 stepping by `dt_s` seconds, which must be a whole number of microseconds
    /// (the firmware's time base) so that time never drifts from `steps * dt`.
    pub fn new(dt_s: f64) -> Result<Self, ClockError> {
        let dt_us = (dt_s * 1e6).round();
        if !((1.0..1e9).contains(&dt_us) && (dt_s * 1e6 - dt_us).abs() < 1e-6) {
            return Err(ClockError::BadStep(dt_s));
        }
        Ok(Self {
            steps: 0,
            dt_us: dt_us as u64,
        })
    }

    /// Simulated microseconds since boot.
    pub fn now_us(&self) -> u64 {
        self.steps * self.dt_us
    }

    /// Simulated seconds since boot.
    pub fn now_s(&self) -> f64 {
        self.now_us() as f64 * 1e-6
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Step length [us].
    pub fn dt_us(&self) -> u64 {
        self.dt_us
    }

    /// Advance by one step: the only place simulated time moves.
    pub fn advance(&mut self) {
        self.steps += 1;
    }
}

/// Paces the loop against some notion of wall-clock time. Implementations may sleep; they never
/// see or change the simulation state.
pub trait Pacer {
    /// Called before the step at simulated time `sim_us`; returns once it is time to compute it.
    fn wait_until(&mut self, sim_us: u64);
}

/// Real time scaled by a speedup factor (`inf`: never sleeps).
#[derive(Debug)]
pub struct WallPacer {
    speedup: f64,
    anchor_wall: Option<Instant>,
    anchor_sim_us: u64,
    resyncs: u64,
}

/// Sleep only when this far ahead of the wall clock, so real time does not cost a syscall per
/// 1 ms step; the schedule is absolute, so the slack never accumulates.
const SLEEP_SLACK: Duration = Duration::from_millis(2);
/// Further behind than this (a stalled or suspended process), re-anchor instead of racing to
/// catch up.
const MAX_LAG: Duration = Duration::from_millis(250);

impl WallPacer {
    /// Pace at `speedup` simulated seconds per wall second; `speedup` must be > 0.
    pub fn new(speedup: f64) -> Self {
        Self {
            speedup,
            anchor_wall: None,
            anchor_sim_us: 0,
            resyncs: 0,
        }
    }

    /// Times the loop fell more than 250 ms behind and restarted its schedule (the machine could
    /// not keep up with the speedup).
    pub fn resyncs(&self) -> u64 {
        self.resyncs
    }
}

impl Pacer for WallPacer {
    fn wait_until(&mut self, sim_us: u64) {
        if !self.speedup.is_finite() {
            return;
        }
        let now = Instant::now();
        let anchor = *self.anchor_wall.get_or_insert_with(|| {
            self.anchor_sim_us = sim_us;
            now
        });
        let sim_ahead_s = sim_us.saturating_sub(self.anchor_sim_us) as f64 * 1e-6;
        let target = anchor + Duration::from_secs_f64(sim_ahead_s / self.speedup);
        if target > now + SLEEP_SLACK {
            std::thread::sleep(target - now);
        } else if now > target + MAX_LAG {
            self.anchor_wall = Some(now);
            self.anchor_sim_us = sim_us;
            self.resyncs += 1;
        }
    }
}

/// The clock the firmware's link protocols are timed by (`Autopilot::set_link_time`), read once
/// per step boundary. Ground stations pace their heartbeats and retries by it.
pub trait LinkClock {
    /// Link time [us] at the step boundary of simulated time `sim_us`; never backwards.
    fn now_us(&mut self, sim_us: u64) -> u64;
}

/// The wall clock (monotonic), microseconds since it was made: what ground stations live in.
#[derive(Debug)]
pub struct WallLinkClock {
    start: Instant,
}

impl WallLinkClock {
    /// Link time 0 now.
    pub fn new() -> Self {
        Self {
            start: Instant::now(),
        }
    }
}

impl Default for WallLinkClock {
    fn default() -> Self {
        Self::new()
    }
}

impl LinkClock for WallLinkClock {
    fn now_us(&mut self, _sim_us: u64) -> u64 {
        self.start.elapsed().as_micros() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_wall_link_clock_counts_wall_time_not_simulated_time() {
        let mut c = WallLinkClock::new();
        let a = c.now_us(3_600_000_000);
        std::thread::sleep(Duration::from_millis(5));
        let b = c.now_us(0);
        assert!(b >= a + 5_000, "{a} -> {b}");
        // An hour of simulated time is no link time (bound only catches simulated time leaking in).
        assert!(a < 60_000_000, "{a}");
    }

    #[test]
    fn test_clock_advances_in_whole_steps() {
        let mut c = SimClock::new(0.001).unwrap();
        assert_eq!((c.now_us(), c.dt_us()), (0, 1000));
        for _ in 0..2500 {
            c.advance();
        }
        assert_eq!(c.now_us(), 2_500_000);
        assert_eq!(c.steps(), 2500);
        assert!((c.now_s() - 2.5).abs() < 1e-12);
    }

    #[test]
    fn test_clock_refuses_unusable_steps() {
        for dt in [0.0, -0.001, 1.5e-7, 0.0010005, f64::NAN, f64::INFINITY] {
            assert!(SimClock::new(dt).is_err(), "{dt}");
        }
        assert_eq!(SimClock::new(0.004).unwrap().dt_us(), 4000);
    }

    #[test]
    fn test_infinite_speedup_never_sleeps() {
        let mut p = WallPacer::new(f64::INFINITY);
        let start = Instant::now();
        p.wait_until(0);
        p.wait_until(3_600_000_000);
        assert_eq!(p.resyncs(), 0);
        // An hour of simulated time did not wait for an hour (bound only catches a real sleep).
        assert!(start.elapsed() < Duration::from_secs(60));
    }
}
