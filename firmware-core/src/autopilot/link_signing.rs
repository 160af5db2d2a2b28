//! Message signing in the autopilot ([`crate::link::signing`] does the work): the check in the
//! receive path between the frame checks and dispatch, SETUP_SIGNING, the clock the timestamps
//! follow, the notice of dropped frames, and the host's API to provision, persist and restore
//! the key and timestamps (bytes only: the host owns the files).

use super::Autopilot;
use crate::link::signing::{
    timestamp_of_unix_us, DropReason, RecordError, Signing, SigningCounts, Verdict, KEY_LEN,
    RECORD_LEN,
};
use crate::link::text::Text;
use crate::link::wire::RawFrame;
use crate::text;
use mavlink::dialects::common::{MavSeverity, SETUP_SIGNING_DATA};

/// Dropped frames are announced (STATUSTEXT) at most this often [us, link time]: a stream of
/// unsigned frames must not become a stream of texts.
const DROP_NOTICE_EVERY_US: u64 = 10_000_000;

/// The signing state and when its last drop notice went out.
#[derive(Clone, Debug, Default)]
pub(super) struct LinkSigning {
    signing: Signing,
    last_notice_us: Option<u64>,
}

impl LinkSigning {
    /// Off.
    pub(super) fn new() -> Self {
        Self::default()
    }
}

impl Autopilot {
    /// Our clock as a signing timestamp: the boot's UNIX time plus link time (which follows the
    /// wall clock, as the peers' timestamps do).
    fn signing_clock(&self) -> u64 {
        timestamp_of_unix_us(
            self.boot
                .unix_time_at_boot_us
                .saturating_add(self.link.now_us()),
        )
    }

    /// The signing check of a frame that passed the frame checks: true to dispatch it. A drop is
    /// counted (also in the link's dropped frames, so SYS_STATUS.errors_comm shows it) and
    /// announced now and then.
    pub(super) fn signing_admits(&mut self, frame: &RawFrame<'_>) -> bool {
        let clock = self.signing_clock();
        match self.signing.signing.check(frame, clock) {
            Verdict::Accept => true,
            Verdict::Drop(reason) => {
                self.link.count_dropped();
                self.notice_drop(reason);
                false
            }
        }
    }

    fn notice_drop(&mut self, reason: DropReason) {
        let now = self.link.now_us();
        if self
            .signing
            .last_notice_us
            .is_some_and(|t| now.saturating_sub(t) < DROP_NOTICE_EVERY_US)
        {
            return;
        }
        self.signing.last_notice_us = Some(now);
        let total = self.signing.signing.counts().dropped();
        self.tx.statustext(
            MavSeverity::MAV_SEVERITY_WARNING,
            text!(
                "Signing: dropped {} frame ({} so far)",
                reason.name(),
                total
            ),
        );
    }

    /// SETUP_SIGNING (it passed the signing check: while signing is on, only a key holder gets
    /// here): a new key, or all zeros to turn signing off. Refused while armed, so a flight
    /// never changes how the link is guarded. The key is never echoed.
    pub(super) fn on_setup_signing(&mut self, s: &SETUP_SIGNING_DATA) {
        if self.modes.armed() {
            self.tx.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                Text::of("Signing: SETUP_SIGNING refused while armed"),
            );
            return;
        }
        let on = self
            .signing
            .signing
            .set_key(&s.secret_key, s.initial_timestamp);
        self.tx.statustext(
            MavSeverity::MAV_SEVERITY_NOTICE,
            Text::of(if on { "Signing on" } else { "Signing off" }),
        );
    }

    /// Set the key from the host (a key provisioned on the vehicle side; all zeros turns signing
    /// off), as SETUP_SIGNING with initial timestamp 0 would. True when signing is on.
    pub fn set_signing_key(&mut self, key: &[u8; KEY_LEN]) -> bool {
        self.signing.signing.set_key(key, 0)
    }

    /// Restore the key and timestamps the host saved (see [`Signing::restore`]); call at boot,
    /// before any datagram. On error nothing changes.
    pub fn restore_signing(&mut self, record: &[u8]) -> Result<(), RecordError> {
        let clock = self.signing_clock();
        self.signing.signing.restore(record, clock)
    }

    /// True (once) when the host should save [`Self::signing_record`] now (or delete its copy
    /// when that is None): the key changed, or the timestamp moved on (every 10 s).
    pub fn take_signing_due(&mut self) -> bool {
        self.signing.signing.take_due()
    }

    /// The key and timestamps to persist, None while signing is off. Holds the secret key: the
    /// host keeps it where only its owner can read it, and never logs it.
    pub fn signing_record(&self) -> Option<[u8; RECORD_LEN]> {
        self.signing.signing.record()
    }

    /// True while signing is on.
    pub fn signing_on(&self) -> bool {
        self.signing.signing.is_on()
    }

    /// Frames dropped by the signing check, per reason.
    pub fn signing_counts(&self) -> SigningCounts {
        self.signing.signing.counts()
    }

    /// Sign a frame from [`Self::poll_transmit`] again for link `link_id`, in place, with the
    /// next timestamp: a host with several links (the SITL's endpoints) sends each its own
    /// link id. False (frame unchanged) while signing is off.
    pub fn sign_for_link(&mut self, frame: &mut [u8], link_id: u8) -> bool {
        let clock = self.signing_clock();
        self.signing.signing.resign(frame, link_id, clock)
    }

    /// [`crate::link::outbox::Outbox::poll_signed`] with our signing state and clock.
    pub(super) fn poll_signed(&mut self, out: &mut [u8]) -> Option<usize> {
        let clock = self.signing_clock();
        let settings = &mut self.settings;
        self.tx.poll_signed(
            out,
            &mut || settings.next_listed(),
            Some((&mut self.signing.signing, clock)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::super::{BootConfig, ARM_FORCE_MAGIC};
    use super::*;
    use crate::link::signing::{MAX_TIMESTAMP, RESTORE_MARGIN_UNITS, STALE_UNITS};
    use crate::link::wire::{gcs, Frames, MAX_FRAME_LEN};
    use mavlink::dialects::common::{MavCmd, MavMessage, MavResult, RADIO_STATUS_DATA};
    use std::string::String;
    use std::vec::Vec;

    const KEY: [u8; KEY_LEN] = [0x5A; KEY_LEN];
    /// 2023-11-14 in UNIX microseconds.
    const BOOT_UNIX_US: u64 = 1_700_000_000_000_000;

    fn autopilot() -> Autopilot {
        Autopilot::new(BootConfig {
            unix_time_at_boot_us: BOOT_UNIX_US,
            ..BootConfig::new(1, 38.867, 121.531, 0.0)
        })
    }

    /// A ground station that signs with `key` (or not at all) on link `link`.
    struct Station {
        signer: Option<Signing>,
        link: u8,
        seq: u8,
    }

    impl Station {
        fn new(key: Option<&[u8; KEY_LEN]>, link: u8) -> Self {
            let signer = key.map(|k| {
                let mut s = Signing::new();
                s.set_key(k, timestamp_of_unix_us(BOOT_UNIX_US));
                s
            });
            Self {
                signer,
                link,
                seq: 0,
            }
        }

        fn datagram(&mut self, msg: &MavMessage) -> Vec<u8> {
            let raw = gcs::frame(self.seq, msg);
            self.seq = self.seq.wrapping_add(1);
            let mut buf = [0u8; MAX_FRAME_LEN];
            let mut n = raw.raw_bytes().len();
            buf[..n].copy_from_slice(raw.raw_bytes());
            if let Some(s) = self.signer.as_mut() {
                n = s.sign(&mut buf, n, self.link, 0);
            }
            buf[..n].to_vec()
        }
    }

    fn arm(force: bool) -> MavMessage {
        let p2 = if force { ARM_FORCE_MAGIC } else { 0.0 };
        gcs::command_long(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, p2, 0.0, 0.0, 0.0, 0.0, 0.0],
            1,
            1,
        )
    }

    fn setup(key: [u8; KEY_LEN], initial_timestamp: u64) -> MavMessage {
        MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA {
            initial_timestamp,
            target_system: 1,
            target_component: 1,
            secret_key: key,
        })
    }

    /// Every queued frame: whether it was signed (and verified by `verifier` if given), decoded.
    fn drain(ap: &mut Autopilot, mut verifier: Option<&mut Signing>) -> Vec<(bool, MavMessage)> {
        let mut out = Vec::new();
        let mut buf = [0u8; MAX_FRAME_LEN];
        while let Some(n) = ap.poll_transmit(&mut buf) {
            let f = Frames::new(&buf[..n]).next().unwrap().unwrap();
            if let Some(v) = verifier.as_deref_mut() {
                assert_eq!(v.check(&f, 0), Verdict::Accept, "msg {}", f.msgid);
            }
            if let Ok(m) = f.parse() {
                out.push((f.signature().is_some(), m));
            }
        }
        out
    }

    fn acks(msgs: &[(bool, MavMessage)]) -> usize {
        msgs.iter()
            .filter(|(_, m)| matches!(m, MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED))
            .count()
    }

    fn texts(msgs: &[(bool, MavMessage)]) -> Vec<String> {
        msgs.iter()
            .filter_map(|(_, m)| match m {
                MavMessage::STATUSTEXT(t) => Some(String::from(t.text.to_str().unwrap_or(""))),
                _ => None,
            })
            .collect()
    }

    /// An autopilot on which SETUP_SIGNING with KEY was accepted (unsigned: signing was off).
    fn signed_autopilot() -> Autopilot {
        let mut ap = autopilot();
        let mut plain = Station::new(None, 0);
        ap.handle_datagram(0, 0, &plain.datagram(&setup(KEY, 0)));
        let out = drain(&mut ap, None);
        assert!(texts(&out).contains(&String::from("Signing on")), "{out:?}");
        assert!(ap.signing_on());
        ap
    }

    #[test]
    fn test_setup_signing_turns_signing_on_and_every_frame_out_is_signed() {
        // GIVEN an autopilot that got SETUP_SIGNING
        let mut ap = signed_autopilot();
        // WHEN it talks (a step's telemetry)
        let fb = crate::feedback::Feedback::at_rest();
        ap.step(1_000_000, &fb);
        // THEN every frame is signed, and a ground station with the key accepts each one
        let mut gcs_side = Signing::new();
        gcs_side.set_key(&KEY, 0);
        let out = drain(&mut ap, Some(&mut gcs_side));
        assert!(out.len() > 3);
        assert!(out.iter().all(|(signed, _)| *signed));
        // AND the host's record holds the state
        assert!(ap.take_signing_due());
        assert!(ap.signing_record().is_some());
    }

    #[test]
    fn test_signing_on_receive_decision_table() {
        // GIVEN signing on, and ground stations with the key, with another key, and without
        let mut ap = signed_autopilot();
        let mut good = Station::new(Some(&KEY), 0);
        let mut stranger = Station::new(Some(&[1; KEY_LEN]), 0);
        let mut plain = Station::new(None, 0);
        let before = ap.link_stats();
        let t = 10_000;
        // WHEN an unsigned and a wrong-key arm arrive
        ap.handle_datagram(t, 0, &plain.datagram(&arm(true)));
        ap.handle_datagram(t, 0, &stranger.datagram(&arm(true)));
        // THEN neither is obeyed nor answered
        let out = drain(&mut ap, None);
        assert_eq!(acks(&out), 0);
        assert!(!ap.is_armed());
        // AND one notice says why, not two
        let notes: Vec<_> = texts(&out);
        assert_eq!(notes, ["Signing: dropped unsigned frame (1 so far)"]);
        // WHEN the key holder arms
        let arm_frame = good.datagram(&arm(true));
        ap.handle_datagram(t, 0, &arm_frame);
        // THEN it is obeyed and answered
        assert_eq!(acks(&drain(&mut ap, None)), 1);
        assert!(ap.is_armed());
        // WHEN its frame is replayed, and an old frame on a new stream arrives
        ap.handle_datagram(t, 0, &arm_frame);
        let mut old = Station::new(Some(&KEY), 7);
        old.signer = Some({
            let mut s = Signing::new();
            s.set_key(
                &KEY,
                timestamp_of_unix_us(BOOT_UNIX_US) - STALE_UNITS - 1000,
            );
            s
        });
        ap.handle_datagram(t, 0, &old.datagram(&arm(true)));
        // AND an unsigned RADIO_STATUS (allow-listed)
        let radio = MavMessage::RADIO_STATUS(RADIO_STATUS_DATA::default());
        ap.handle_datagram(t, 0, &plain.datagram(&radio));
        // THEN the replay and the stale frame get no answer; each reason is counted
        assert_eq!(acks(&drain(&mut ap, None)), 0);
        let s = ap.link_stats();
        let one_each = SigningCounts {
            unsigned: 1,
            bad_signature: 1,
            replay: 1,
            stale: 1,
            allowed_unsigned: 1,
        };
        assert_eq!(s.signing, one_each);
        assert_eq!(s.frames_dropped - before.frames_dropped, 4);
        // accepted: the key holder's arm and the RADIO_STATUS
        assert_eq!(s.frames_received - before.frames_received, 2);
    }

    #[test]
    fn test_setup_signing_needs_the_key_to_change_and_not_while_armed() {
        let mut ap = signed_autopilot();
        let mut plain = Station::new(None, 0);
        let mut good = Station::new(Some(&KEY), 0);
        // An unsigned SETUP_SIGNING cannot turn signing off.
        ap.handle_datagram(0, 0, &plain.datagram(&setup([0; KEY_LEN], 0)));
        assert!(ap.signing_on());
        // Armed: refused, even from the key holder.
        ap.handle_datagram(0, 0, &good.datagram(&arm(true)));
        assert!(ap.is_armed());
        let _ = drain(&mut ap, None);
        ap.handle_datagram(0, 0, &good.datagram(&setup([0; KEY_LEN], 0)));
        let out = drain(&mut ap, None);
        assert!(ap.signing_on());
        assert!(texts(&out)
            .iter()
            .any(|t| t.contains("refused while armed")));
        // Disarmed: the key holder's zero key turns it off; frames go out unsigned again.
        let disarm = gcs::command_long(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [0.0, ARM_FORCE_MAGIC, 0.0, 0.0, 0.0, 0.0, 0.0],
            1,
            1,
        );
        ap.handle_datagram(0, 0, &good.datagram(&disarm));
        assert!(!ap.is_armed());
        ap.handle_datagram(0, 0, &good.datagram(&setup([0; KEY_LEN], 0)));
        let out = drain(&mut ap, None);
        assert!(!ap.signing_on());
        assert!(texts(&out).contains(&String::from("Signing off")));
        assert!(out.iter().all(|(signed, _)| !signed));
        assert!(ap.take_signing_due());
        assert!(ap.signing_record().is_none());
    }

    #[test]
    fn test_sign_for_link_gives_each_link_its_id() {
        let mut ap = signed_autopilot();
        ap.step(1_000_000, &crate::feedback::Feedback::at_rest());
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = ap.poll_transmit(&mut buf).unwrap();
        let link = |b: &[u8]| Frames::new(b).next().unwrap().unwrap().signature().unwrap()[0];
        assert_eq!(link(&buf[..n]), 0);
        assert!(ap.sign_for_link(&mut buf[..n], 1));
        assert_eq!(link(&buf[..n]), 1);
        let mut off = autopilot();
        assert!(!off.sign_for_link(&mut buf[..n], 1));
    }

    #[test]
    fn test_restored_autopilot_refuses_frames_from_before_the_restart() {
        // GIVEN a vehicle that obeyed a signed arm, saved its record and restarted
        let mut ap = signed_autopilot();
        let mut good = Station::new(Some(&KEY), 0);
        let frame = good.datagram(&arm(true));
        ap.handle_datagram(0, 0, &frame);
        assert!(ap.is_armed());
        let record = ap.signing_record().unwrap();
        let mut again = autopilot();
        again.restore_signing(&record).unwrap();
        assert!(again.signing_on());
        // WHEN the arm frame is replayed
        again.handle_datagram(0, 0, &frame);
        // THEN it is refused
        assert!(!again.is_armed());
        assert_eq!(again.link_stats().signing.dropped(), 1);
        // AND its own timestamps start past everything before the restart
        again.step(1_000_000, &crate::feedback::Feedback::at_rest());
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = again.poll_transmit(&mut buf).unwrap();
        let f = Frames::new(&buf[..n]).next().unwrap().unwrap();
        let u48 = |b: &[u8]| {
            let mut x = [0u8; 8];
            x[..b.len()].copy_from_slice(b);
            u64::from_le_bytes(x)
        };
        let ts = u48(&f.signature().unwrap()[1..7]);
        let saved = u48(&record[36..44]);
        assert!(ts >= saved + RESTORE_MARGIN_UNITS, "{ts} {saved}");
        assert!(ts < MAX_TIMESTAMP);
        // AND a damaged record is refused
        let mut bad = record;
        bad[10] ^= 1;
        assert_eq!(autopilot().restore_signing(&bad), Err(RecordError::Check));
    }
}
