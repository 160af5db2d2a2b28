//! The link clock, the one owner of "link time": the clock ground stations live in. They pace
//! HEARTBEATs, offboard setpoints and transfer retries by their own (wall) clock, so the timeouts
//! that watch them (FS_LINK_TIMEOUT, FS_OFFB_TIMEOUT, SIM_LINK_OUT_S, mission transfer timeouts)
//! run on link time. The host supplies it ([`super::Autopilot::set_link_time`]: the wall clock in
//! the SITL, whatever the speedup); a host that supplies none (a flight controller whose control
//! loop runs on the wall clock already) gets the time of its `step` and `handle_datagram` calls.
//! The firmware never reads a clock. Everything else is simulated time.

/// Link time: the host's, or the control time when the host gives none; never backwards.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct LinkClock {
    /// The latest link time the host supplied [us], once it supplies one.
    host_us: Option<u64>,
    /// Link time as last advanced [us].
    now_us: u64,
}

impl LinkClock {
    /// Link time 0; it follows the control time until the host supplies its own.
    pub(super) const fn new() -> Self {
        Self {
            host_us: None,
            now_us: 0,
        }
    }

    /// The host's link clock reads `link_us`; from now on link time is the host's only.
    pub(super) fn set(&mut self, link_us: u64) {
        self.host_us = Some(link_us);
        self.now_us = self.now_us.max(link_us);
    }

    /// Advance at control time `control_us`; link time then [us]: the host's link time if it
    /// supplies one, else `control_us`.
    pub(super) fn advance(&mut self, control_us: u64) -> u64 {
        let t = self.host_us.unwrap_or(control_us);
        self.now_us = self.now_us.max(t);
        self.now_us
    }

    /// Link time as last advanced [us].
    pub(super) fn now_us(&self) -> u64 {
        self.now_us
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_no_host_clock_link_time_is_control_time() {
        // GIVEN a host that never supplies link time (control loop on the wall clock)
        let mut c = LinkClock::new();
        // WHEN control time passes
        // THEN link time is control time
        assert_eq!(c.advance(8_000_000), 8_000_000);
        assert_eq!(c.now_us(), 8_000_000);
    }

    #[test]
    fn test_host_clock_link_time_ignores_control_time() {
        // GIVEN a host at 1000x: 1 s of control time per ms of its link clock
        let mut c = LinkClock::new();
        c.set(1_000);
        // WHEN 10 s of control time pass in 10 ms of link time
        assert_eq!(c.advance(1_000_000), 1_000);
        c.set(11_000);
        // THEN link time is the host's
        assert_eq!(c.advance(11_000_000), 11_000);
    }

    #[test]
    fn test_host_clock_going_back_holds() {
        // GIVEN link time at 5 s
        let mut c = LinkClock::new();
        c.set(5_000_000);
        // WHEN the host's clock reads earlier
        c.set(1_000);
        // THEN link time stays, and moves on once the host's clock passes it
        assert_eq!(c.advance(0), 5_000_000);
        c.set(6_000_000);
        assert_eq!(c.advance(0), 6_000_000);
    }
}
