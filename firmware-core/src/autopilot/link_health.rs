//! Link health: the link clock, ground-station liveness (which peers are ground stations, link
//! lost once per loss, regained on their next HEARTBEAT), the timing of an injected link blackout
//! (SIM_LINK_OUT), and the receive counters. What to do about a lost link is the failsafes' job.

use super::link_clock::LinkClock;
use crate::link::outbox::Outbox;
use crate::link::peers::PeerTable;
use crate::link::text::Text;
use crate::params::{Param, ParamStore};
use crate::text;
use mavlink::dialects::common::MavSeverity;

/// A blackout starts this long after it was asked for [us, link time], so the PARAM_VALUE or
/// COMMAND_ACK that confirms it still gets out.
const BLACKOUT_DELAY_US: u64 = 200_000;
/// The end of a blackout is announced this long after it [us, link time]: a host re-reads
/// `Autopilot::sim_settings` only after a step's frames went out (and maybe not every step)
/// and drops what it sends until it has seen the link back, which would swallow a notice sent at
/// the end itself.
const NOTICE_DELAY_US: u64 = 200_000;

/// State of an injected link blackout (link time).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Blackout {
    /// When it starts [us].
    start_us: Option<u64>,
    /// When it ends [us].
    end_us: Option<u64>,
    /// When "blackout over" is to be sent [us] (after the end, once the link is back).
    notice_us: Option<u64>,
}

/// Link clock, liveness, blackout and receive counters.
#[derive(Clone, Debug)]
pub(super) struct LinkHealth {
    clock: LinkClock,
    peers: PeerTable,
    lost: bool,
    blackout: Blackout,
    received: u32,
    dropped: u32,
}

impl LinkHealth {
    /// Nothing heard yet; link time 0 (see [`LinkClock`]).
    pub(super) fn new() -> Self {
        Self {
            clock: LinkClock::new(),
            peers: PeerTable::default(),
            lost: false,
            blackout: Blackout::default(),
            received: 0,
            dropped: 0,
        }
    }

    /// Advance the link clock at control time `control_us`; link time then [us] (see
    /// [`LinkClock::advance`]).
    pub(super) fn advance(&mut self, control_us: u64) -> u64 {
        self.clock.advance(control_us)
    }

    /// Link time as last advanced [us].
    pub(super) fn now_us(&self) -> u64 {
        self.clock.now_us()
    }

    /// The host's link clock reads `link_us` (see [`LinkClock::set`]).
    pub(super) fn set_link_time(&mut self, link_us: u64) {
        self.clock.set(link_us);
    }

    /// A ground station's HEARTBEAT from host peer `peer` at link time `link_now`; a lost link
    /// is regained (STATUSTEXT NOTICE).
    pub(super) fn on_gcs_heartbeat(&mut self, peer: u8, link_now: u64, tx: &mut Outbox) {
        self.peers.heartbeat(peer, link_now);
        if self.lost {
            self.lost = false;
            tx.statustext(MavSeverity::MAV_SEVERITY_NOTICE, Text::of("Link regained"));
        }
    }

    /// True once per loss: ground stations were heard and none for `timeout_s` (link time).
    pub(super) fn poll_loss(&mut self, link_now: u64, timeout_s: f32) -> bool {
        let timeout_us = (timeout_s as f64 * 1e6) as u64;
        let newly = !self.lost && self.peers.all_lost(link_now, timeout_us);
        self.lost |= newly;
        newly
    }

    /// Ground stations lost (until one sends a HEARTBEAT again).
    pub(super) fn is_lost(&self) -> bool {
        self.lost
    }

    /// Count a frame accepted for dispatch.
    pub(super) fn count_received(&mut self) {
        self.received = self.received.wrapping_add(1);
    }

    /// Count a frame (or a run of unreadable bytes) dropped.
    pub(super) fn count_dropped(&mut self) {
        self.dropped = self.dropped.wrapping_add(1);
    }

    /// Frames accepted, and frames dropped.
    pub(super) fn rx_counts(&self) -> (u32, u32) {
        (self.received, self.dropped)
    }

    /// Whether the injected blackout is on now (the host drops every datagram both ways).
    pub(super) fn blackout_active(&self) -> bool {
        let now = self.now_us();
        matches!(
            (self.blackout.start_us, self.blackout.end_us),
            (Some(s), Some(e)) if now >= s && now < e
        )
    }

    /// Keep the blackout in step with SIM_LINK_OUT (call after every parameter change): wanted
    /// and not scheduled starts one (STATUSTEXT), no longer wanted cancels it.
    pub(super) fn sync_blackout(&mut self, params: &ParamStore, tx: &mut Outbox) {
        let wanted = params.get(Param::SIM_LINK_OUT) == 1.0;
        let scheduled = self.blackout.start_us.is_some();
        if wanted && !scheduled {
            let start = self.now_us().saturating_add(BLACKOUT_DELAY_US);
            let len_s = params.get(Param::SIM_LINK_OUT_S);
            let end = start.saturating_add((len_s as f64 * 1e6) as u64);
            // A new blackout supersedes the notice of an earlier one still pending.
            self.blackout = Blackout {
                start_us: Some(start),
                end_us: Some(end),
                notice_us: None,
            };
            tx.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                text!("SIM: link blackout for {:.0} s", len_s),
            );
        } else if !wanted && scheduled {
            self.blackout = Blackout::default();
        }
    }

    /// Called every step: true when a blackout's time is over now (the caller clears
    /// SIM_LINK_OUT); announces the end once the link is back.
    pub(super) fn poll_blackout(&mut self, link_now: u64, tx: &mut Outbox) -> bool {
        let mut ended = false;
        if let Some(end) = self.blackout.end_us {
            if link_now >= end {
                self.blackout = Blackout {
                    notice_us: Some(end.saturating_add(NOTICE_DELAY_US)),
                    ..Blackout::default()
                };
                ended = true;
            }
        }
        if let Some(due) = self.blackout.notice_us {
            if link_now >= due {
                self.blackout.notice_us = None;
                tx.statustext(
                    MavSeverity::MAV_SEVERITY_NOTICE,
                    text!("SIM: link blackout over"),
                );
            }
        }
        ended
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TIMEOUT_S: f32 = 2.0;

    /// A link on which one ground station (peer 0) sent a HEARTBEAT at link time 0.
    fn heard_at_zero() -> (LinkHealth, Outbox) {
        let mut link = LinkHealth::new();
        let mut tx = Outbox::new(1, 1);
        link.on_gcs_heartbeat(0, 0, &mut tx);
        (link, tx)
    }

    #[test]
    fn test_nothing_heard_silence_is_never_a_loss() {
        // GIVEN no ground station ever heard
        let mut link = LinkHealth::new();
        // WHEN a long time passes
        // THEN the link is not lost (a script that never sends HEARTBEATs never arms it)
        assert!(!link.poll_loss(1_000_000_000, TIMEOUT_S));
        assert!(!link.is_lost());
    }

    #[test]
    fn test_heard_silent_past_timeout_lost_once_then_regained() {
        // GIVEN a ground station heard at 0
        let (mut link, mut tx) = heard_at_zero();
        // WHEN it stays silent up to the timeout, and past it
        assert!(!link.poll_loss(2_000_000, TIMEOUT_S));
        assert!(link.poll_loss(2_000_001, TIMEOUT_S));
        // THEN the loss is reported once
        assert!(!link.poll_loss(3_000_000, TIMEOUT_S));
        assert!(link.is_lost());
        // AND its next HEARTBEAT regains the link, with a notice
        link.on_gcs_heartbeat(0, 3_000_000, &mut tx);
        assert!(!link.is_lost());
        assert_eq!(tx.drain_texts(), ["Link regained"]);
    }

    #[test]
    fn test_heard_second_peer_alive_link_kept() {
        // GIVEN two ground stations, one silent since 0
        let (mut link, mut tx) = heard_at_zero();
        link.on_gcs_heartbeat(1, 2_500_000, &mut tx);
        // WHEN the first is past the timeout
        // THEN the link is kept
        assert!(!link.poll_loss(3_000_000, TIMEOUT_S));
        assert!(tx.drain_texts().is_empty());
    }

    #[test]
    fn test_sim_link_out_set_blackout_starts_late_ends_and_is_announced_after() {
        // GIVEN SIM_LINK_OUT set for 3 s at link time 1 s
        let mut link = LinkHealth::new();
        let mut tx = Outbox::new(1, 1);
        let mut params = ParamStore::new();
        params.set(Param::SIM_LINK_OUT, 1.0).unwrap();
        params.set(Param::SIM_LINK_OUT_S, 3.0).unwrap();
        link.advance(1_000_000);
        // WHEN the blackout is synced
        link.sync_blackout(&params, &mut tx);
        assert_eq!(tx.drain_texts(), ["SIM: link blackout for 3 s"]);
        // THEN it starts BLACKOUT_DELAY_US later
        assert!(!link.blackout_active());
        link.advance(1_000_000 + BLACKOUT_DELAY_US);
        assert!(link.blackout_active());
        // AND ends 3 s after that, asking the caller to clear SIM_LINK_OUT
        let end = 1_000_000 + BLACKOUT_DELAY_US + 3_000_000;
        let poll_at = |link: &mut LinkHealth, t: u64, tx: &mut Outbox| {
            let now = link.advance(t);
            link.poll_blackout(now, tx)
        };
        assert!(!poll_at(&mut link, end - 1, &mut tx));
        assert!(poll_at(&mut link, end, &mut tx));
        assert!(!link.blackout_active());
        // AND the end is announced NOTICE_DELAY_US later, once
        assert!(tx.drain_texts().is_empty());
        poll_at(&mut link, end + NOTICE_DELAY_US, &mut tx);
        poll_at(&mut link, end + 2 * NOTICE_DELAY_US, &mut tx);
        assert_eq!(tx.drain_texts(), ["SIM: link blackout over"]);
    }

    #[test]
    fn test_blackout_scheduled_sim_link_out_cleared_cancels() {
        // GIVEN a scheduled blackout
        let mut link = LinkHealth::new();
        let mut tx = Outbox::new(1, 1);
        let mut params = ParamStore::new();
        params.set(Param::SIM_LINK_OUT, 1.0).unwrap();
        link.sync_blackout(&params, &mut tx);
        // WHEN SIM_LINK_OUT is cleared before it starts
        params.set(Param::SIM_LINK_OUT, 0.0).unwrap();
        link.sync_blackout(&params, &mut tx);
        // THEN it never starts
        link.advance(BLACKOUT_DELAY_US + 1);
        assert!(!link.blackout_active());
        let now = link.now_us();
        assert!(!link.poll_blackout(now, &mut tx));
    }
}
