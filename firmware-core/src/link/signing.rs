//! MAVLink 2 message signing, onboard side: the secret key, our timestamp, the table of incoming
//! streams, and what uses them: the check of an incoming frame ([`Signing::check`]), the
//! signature of an outgoing one ([`Signing::sign`], [`Signing::resign`]), and the record the host
//! persists ([`Signing::record`], [`Signing::restore`]). No I/O and no heap: the host stores the
//! record's bytes and hands them back at boot, as it does with parameters.
//!
//! The rules are MAVLink's (mavlink.io, "Message Signing"), as pymavlink implements them:
//!
//! - signature = the first 48 bits of SHA-256(secret key + header + payload + CRC + link id +
//!   timestamp); the timestamp counts 10 us since 2015-01-01 GMT; a signed frame has
//!   incompatibility flag [`IFLAG_SIGNED`] and a 13-byte block (link id, timestamp, signature);
//! - a stream is (link id, system id, component id) of the sender; a frame whose timestamp is not
//!   newer than the last accepted one of its stream is a replay; one more than a minute behind
//!   our timestamp is stale;
//! - our timestamp is the largest of the clock, every timestamp we sent (each frame takes the
//!   next one) and every timestamp we accepted.
//!
//! Unlike pymavlink, a stream's timestamp moves only once the signature checks out, so a forged
//! frame cannot push a stream ahead and lock its owner out.

use super::wire::{RawFrame, IFLAG_SIGNED, SIGNATURE_LEN, STX_V2, V2_HEADER};
use mavlink::dialects::common::MavMessage;
use mavlink::Message;
use sha2::{Digest, Sha256};

/// Length of the secret key [bytes].
pub const KEY_LEN: usize = 32;
/// Streams remembered for replay detection; when full, the one with the oldest timestamp goes.
pub const MAX_STREAMS: usize = 16;
/// One minute in timestamp units (10 us): older frames are stale.
pub const STALE_UNITS: u64 = 6_000_000;
/// 2015-01-01 00:00:00 GMT in UNIX seconds, the timestamp's epoch.
pub const EPOCH_2015_UNIX_S: u64 = 1_420_070_400;
/// The record is due to be saved again once our timestamp has moved this far past the saved one
/// (10 s in timestamp units; MAVLink asks for at least once a minute).
pub const SAVE_EVERY_UNITS: u64 = 1_000_000;
/// After a restart our timestamp starts at least this far past the saved one: one save interval
/// (what may have been used since the last save) plus a minute plus a second, so that every frame
/// accepted before the restart is stale after it, even after a crash.
pub const RESTORE_MARGIN_UNITS: u64 = SAVE_EVERY_UNITS + STALE_UNITS + 100_000;
/// Largest timestamp the 48-bit field holds.
pub const MAX_TIMESTAMP: u64 = (1 << 48) - 1;
/// Messages accepted without a valid signature while signing is on: RADIO_STATUS (109), which
/// telemetry radios inject and cannot sign (MAVLink's own example). Nothing else: an unsigned
/// HEARTBEAT would let anyone keep the link-loss failsafe from firing.
pub const ALLOWED_UNSIGNED: [u32; 1] = [109];

/// Bytes of a record: magic, key, timestamp, stream count, the streams, a check.
pub const RECORD_LEN: usize = 4 + KEY_LEN + 8 + 1 + MAX_STREAMS * STREAM_BYTES + 4;
/// First bytes of a record (format version 1).
const RECORD_MAGIC: [u8; 4] = *b"MSG1";
/// One stream in a record: link id, system id, component id, 48-bit timestamp.
const STREAM_BYTES: usize = 9;

/// The timestamp (10 us since 2015-01-01 GMT) of a UNIX time [us]; 0 before 2015.
pub fn timestamp_of_unix_us(unix_us: u64) -> u64 {
    (unix_us.saturating_sub(EPOCH_2015_UNIX_S * 1_000_000) / 10).min(MAX_TIMESTAMP)
}

/// Why an incoming frame was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DropReason {
    /// No signature (or MAVLink 1), and not on the allow-list.
    Unsigned,
    /// Signed, but not with our key (or altered on the way).
    BadSignature,
    /// Timestamp not newer than the last accepted one of its stream.
    Replay,
    /// Timestamp more than a minute behind ours.
    Stale,
}

impl DropReason {
    /// Short name for texts and logs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Unsigned => "unsigned",
            Self::BadSignature => "bad signature",
            Self::Replay => "replayed",
            Self::Stale => "stale",
        }
    }
}

/// What [`Signing::check`] decided about an incoming frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Dispatch it: signing is off, or the signature is good and fresh, or the message is on the
    /// allow-list.
    Accept,
    /// Drop it (counted).
    Drop(DropReason),
}

/// Frames dropped by the signing check, per reason, and allow-listed frames let through.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SigningCounts {
    /// Unsigned (or MAVLink 1).
    pub unsigned: u32,
    /// Signed with another key, or altered.
    pub bad_signature: u32,
    /// Replayed.
    pub replay: u32,
    /// More than a minute old.
    pub stale: u32,
    /// Accepted without a valid signature because the allow-list has them.
    pub allowed_unsigned: u32,
}

impl SigningCounts {
    /// Frames dropped, all reasons.
    pub fn dropped(&self) -> u32 {
        self.unsigned
            .wrapping_add(self.bad_signature)
            .wrapping_add(self.replay)
            .wrapping_add(self.stale)
    }

    fn count(&mut self, reason: DropReason) {
        let c = match reason {
            DropReason::Unsigned => &mut self.unsigned,
            DropReason::BadSignature => &mut self.bad_signature,
            DropReason::Replay => &mut self.replay,
            DropReason::Stale => &mut self.stale,
        };
        *c = c.wrapping_add(1);
    }
}

/// Why a record could not be restored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordError {
    /// Not [`RECORD_LEN`] bytes.
    Length,
    /// Not a signing record of this format.
    Magic,
    /// The check does not match: the record is damaged.
    Check,
    /// A zero key or a stream count above [`MAX_STREAMS`].
    Content,
}

/// The last accepted timestamp of one incoming stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Stream {
    link_id: u8,
    sysid: u8,
    compid: u8,
    timestamp: u64,
}

/// Signing state: off until a key is set.
#[derive(Clone)]
pub struct Signing {
    key: Option<[u8; KEY_LEN]>,
    /// Our timestamp: the largest sent, accepted or set.
    timestamp: u64,
    streams: [Option<Stream>; MAX_STREAMS],
    counts: SigningCounts,
    /// Our timestamp when the record was last taken for saving.
    saved_timestamp: u64,
    /// The key changed since the record was last taken.
    key_changed: bool,
}

// The key never goes into a log line.
impl core::fmt::Debug for Signing {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Signing")
            .field("on", &self.is_on())
            .field("timestamp", &self.timestamp)
            .field("counts", &self.counts)
            .finish_non_exhaustive()
    }
}

impl Default for Signing {
    fn default() -> Self {
        Self::new()
    }
}

impl Signing {
    /// Off: no key, nothing checked, nothing signed.
    pub const fn new() -> Self {
        Self {
            key: None,
            timestamp: 0,
            streams: [None; MAX_STREAMS],
            counts: SigningCounts {
                unsigned: 0,
                bad_signature: 0,
                replay: 0,
                stale: 0,
                allowed_unsigned: 0,
            },
            saved_timestamp: 0,
            key_changed: false,
        }
    }

    /// True when a key is set: incoming frames are checked, outgoing ones signed.
    pub fn is_on(&self) -> bool {
        self.key.is_some()
    }

    /// Our timestamp (the last one sent, accepted or set).
    pub fn timestamp(&self) -> u64 {
        self.timestamp
    }

    /// Drops and allow-listed frames so far.
    pub fn counts(&self) -> SigningCounts {
        self.counts
    }

    /// Set the key (SETUP_SIGNING, or the host's provisioning). A key of all zeros turns signing
    /// off. A new key starts an empty stream table (the same key again keeps it), and our
    /// timestamp becomes at least `initial_timestamp` (capped to 48 bits). True when signing is
    /// on afterwards.
    pub fn set_key(&mut self, key: &[u8; KEY_LEN], initial_timestamp: u64) -> bool {
        let key = key.iter().any(|&b| b != 0).then_some(*key);
        if key != self.key {
            self.streams = [None; MAX_STREAMS];
        }
        self.key = key;
        self.timestamp = self.timestamp.max(initial_timestamp.min(MAX_TIMESTAMP - 1));
        self.key_changed = true;
        self.is_on()
    }

    /// Decide about an incoming frame, with `clock` our clock's timestamp now; drops are counted.
    pub fn check(&mut self, frame: &RawFrame<'_>, clock: u64) -> Verdict {
        let Some(key) = self.key else {
            return Verdict::Accept;
        };
        let reason = match frame.signature() {
            None => DropReason::Unsigned,
            Some(block) => match self.verify(&key, frame, block, clock) {
                Ok(()) => return Verdict::Accept,
                Err(reason) => reason,
            },
        };
        if ALLOWED_UNSIGNED.contains(&frame.msgid) {
            self.counts.allowed_unsigned = self.counts.allowed_unsigned.wrapping_add(1);
            return Verdict::Accept;
        }
        self.counts.count(reason);
        Verdict::Drop(reason)
    }

    fn verify(
        &mut self,
        key: &[u8; KEY_LEN],
        frame: &RawFrame<'_>,
        block: &[u8],
        clock: u64,
    ) -> Result<(), DropReason> {
        let signed = &frame.bytes[..frame.bytes.len() - 6];
        if !same(&digest48(key, signed), &block[7..13]) {
            return Err(DropReason::BadSignature);
        }
        let link_id = block[0];
        let ts = u48(&block[1..7]);
        let slot = self
            .streams
            .iter()
            .position(|s| matches!(s, Some(s) if (s.link_id, s.sysid, s.compid) == (link_id, frame.sysid, frame.compid)));
        if let Some(Some(s)) = slot.map(|i| self.streams[i]) {
            if ts <= s.timestamp {
                return Err(DropReason::Replay);
            }
        }
        if ts.saturating_add(STALE_UNITS) < self.timestamp.max(clock) {
            return Err(DropReason::Stale);
        }
        let stream = Stream {
            link_id,
            sysid: frame.sysid,
            compid: frame.compid,
            timestamp: ts,
        };
        let i = slot
            .or_else(|| self.streams.iter().position(Option::is_none))
            .unwrap_or_else(|| self.oldest_stream());
        self.streams[i] = Some(stream);
        self.timestamp = self.timestamp.max(ts);
        Ok(())
    }

    /// Index of the stream with the oldest timestamp (the table is full).
    fn oldest_stream(&self) -> usize {
        let mut oldest = 0;
        for (i, s) in self.streams.iter().enumerate() {
            let t = s.map_or(0, |s| s.timestamp);
            if t < self.streams[oldest].map_or(0, |s| s.timestamp) {
                oldest = i;
            }
        }
        oldest
    }

    /// The next timestamp to send with: one past ours, or the clock if that is ahead.
    fn next_timestamp(&mut self, clock: u64) -> u64 {
        self.timestamp = (self.timestamp + 1).max(clock).min(MAX_TIMESTAMP);
        self.timestamp
    }

    /// Sign the unsigned MAVLink 2 frame `buf[..len]` for link `link_id`: set the flag, redo the
    /// CRC, append the signature block (`buf` needs 13 bytes of room). Returns the new length;
    /// `len` unchanged when signing is off or the frame is not an unsigned MAVLink 2 frame that
    /// fits.
    pub fn sign(&mut self, buf: &mut [u8], len: usize, link_id: u8, clock: u64) -> usize {
        if self.key.is_none()
            || len < 1 + V2_HEADER + 2
            || buf.len() < len + SIGNATURE_LEN
            || buf[0] != STX_V2
            || buf[2] & IFLAG_SIGNED != 0
            || 1 + V2_HEADER + buf[1] as usize + 2 != len
        {
            return len;
        }
        buf[2] |= IFLAG_SIGNED;
        let crc_at = len - 2;
        let crc = mavlink::calculate_crc(&buf[1..crc_at], extra_crc(buf));
        buf[crc_at..len].copy_from_slice(&crc.to_le_bytes());
        self.write_block(&mut buf[..len + SIGNATURE_LEN], link_id, clock);
        len + SIGNATURE_LEN
    }

    /// Sign a frame that [`Self::sign`] signed again, for link `link_id`, with the next
    /// timestamp (the host sends one frame on several links). False when signing is off or
    /// `frame` is not a whole signed MAVLink 2 frame.
    pub fn resign(&mut self, frame: &mut [u8], link_id: u8, clock: u64) -> bool {
        if self.key.is_none() || !is_signed_v2(frame) {
            return false;
        }
        self.write_block(frame, link_id, clock);
        true
    }

    /// Fill the last 13 bytes of the signed frame `frame`: link id, next timestamp, signature.
    fn write_block(&mut self, frame: &mut [u8], link_id: u8, clock: u64) {
        let Some(key) = self.key else {
            return;
        };
        let at = frame.len() - SIGNATURE_LEN;
        let ts = self.next_timestamp(clock);
        frame[at] = link_id;
        frame[at + 1..at + 7].copy_from_slice(&ts.to_le_bytes()[..6]);
        let sig = digest48(&key, &frame[..at + 7]);
        frame[at + 7..].copy_from_slice(&sig);
    }

    /// True (once) when the record should be saved: the key changed, or our timestamp moved
    /// [`SAVE_EVERY_UNITS`] past the last save. The host then saves [`Self::record`] (or deletes
    /// its copy when that is None).
    pub fn take_due(&mut self) -> bool {
        let due = self.key_changed
            || (self.is_on() && self.timestamp >= self.saved_timestamp + SAVE_EVERY_UNITS);
        if due {
            self.key_changed = false;
            self.saved_timestamp = self.timestamp;
        }
        due
    }

    /// What the host persists: key, timestamp and streams, with a check; None when off.
    pub fn record(&self) -> Option<[u8; RECORD_LEN]> {
        let key = self.key?;
        let mut r = [0u8; RECORD_LEN];
        r[..4].copy_from_slice(&RECORD_MAGIC);
        r[4..36].copy_from_slice(&key);
        r[36..44].copy_from_slice(&self.timestamp.to_le_bytes());
        let mut n = 0;
        for s in self.streams.iter().flatten() {
            let at = 45 + n * STREAM_BYTES;
            r[at] = s.link_id;
            r[at + 1] = s.sysid;
            r[at + 2] = s.compid;
            r[at + 3..at + 9].copy_from_slice(&s.timestamp.to_le_bytes()[..6]);
            n += 1;
        }
        r[44] = n as u8;
        let check = record_check(&r[..RECORD_LEN - 4]);
        r[RECORD_LEN - 4..].copy_from_slice(&check);
        Some(r)
    }

    /// Turn signing on from a saved record at boot, `clock` our clock's timestamp. Our timestamp
    /// starts at the larger of the clock and the saved one plus [`RESTORE_MARGIN_UNITS`], so no
    /// frame accepted before the restart is accepted again; the saved streams are kept too. The
    /// record is then due to be saved at once. On error nothing changes.
    pub fn restore(&mut self, record: &[u8], clock: u64) -> Result<(), RecordError> {
        if record.len() != RECORD_LEN {
            return Err(RecordError::Length);
        }
        if record[..4] != RECORD_MAGIC {
            return Err(RecordError::Magic);
        }
        if !same(
            &record_check(&record[..RECORD_LEN - 4]),
            &record[RECORD_LEN - 4..],
        ) {
            return Err(RecordError::Check);
        }
        let mut key = [0u8; KEY_LEN];
        key.copy_from_slice(&record[4..36]);
        let n = record[44] as usize;
        if key.iter().all(|&b| b == 0) || n > MAX_STREAMS {
            return Err(RecordError::Content);
        }
        let mut ts = [0u8; 8];
        ts.copy_from_slice(&record[36..44]);
        let saved = u64::from_le_bytes(ts).min(MAX_TIMESTAMP);
        let mut streams = [None; MAX_STREAMS];
        for (i, s) in streams.iter_mut().enumerate().take(n) {
            let at = 45 + i * STREAM_BYTES;
            *s = Some(Stream {
                link_id: record[at],
                sysid: record[at + 1],
                compid: record[at + 2],
                timestamp: u48(&record[at + 3..at + 9]),
            });
        }
        self.key = Some(key);
        self.streams = streams;
        self.timestamp = self
            .timestamp
            .max(clock)
            .max((saved + RESTORE_MARGIN_UNITS).min(MAX_TIMESTAMP - 1));
        self.saved_timestamp = saved;
        self.key_changed = true;
        Ok(())
    }
}

/// The unsigned copy of a signed MAVLink 2 frame (flag cleared, signature block removed, CRC
/// redone) into `out`, for logs (MAVLink's rule: logs hold no signatures); its length. None
/// when `frame` is not a whole signed MAVLink 2 frame or `out` is too small.
pub fn strip_signature(frame: &[u8], out: &mut [u8]) -> Option<usize> {
    if !is_signed_v2(frame) {
        return None;
    }
    let len = frame.len() - SIGNATURE_LEN;
    let out = out.get_mut(..len)?;
    out.copy_from_slice(&frame[..len]);
    out[2] &= !IFLAG_SIGNED;
    let crc = mavlink::calculate_crc(&out[1..len - 2], extra_crc(out));
    out[len - 2..].copy_from_slice(&crc.to_le_bytes());
    Some(len)
}

/// True when `frame` is exactly one signed MAVLink 2 frame by its header.
fn is_signed_v2(frame: &[u8]) -> bool {
    frame.len() > 1 + V2_HEADER
        && frame[0] == STX_V2
        && frame[2] & IFLAG_SIGNED != 0
        && frame.len() == 1 + V2_HEADER + frame[1] as usize + 2 + SIGNATURE_LEN
}

/// CRC_EXTRA of the message id in the MAVLink 2 header at the start of `frame`.
fn extra_crc(frame: &[u8]) -> u8 {
    MavMessage::extra_crc(u32::from_le_bytes([frame[7], frame[8], frame[9], 0]))
}

/// The first 48 bits of SHA-256(key + data).
fn digest48(key: &[u8; KEY_LEN], data: &[u8]) -> [u8; 6] {
    let hash = Sha256::new()
        .chain_update(key)
        .chain_update(data)
        .finalize();
    let mut out = [0u8; 6];
    out.copy_from_slice(&hash[..6]);
    out
}

/// The check of a record's bytes: the first 32 bits of their SHA-256.
fn record_check(bytes: &[u8]) -> [u8; 4] {
    let hash = Sha256::digest(bytes);
    [hash[0], hash[1], hash[2], hash[3]]
}

/// A 48-bit little-endian number.
fn u48(b: &[u8]) -> u64 {
    let mut x = [0u8; 8];
    x[..6].copy_from_slice(&b[..6]);
    u64::from_le_bytes(x)
}

/// Equal bytes, compared in time that does not depend on where they differ.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::wire::{self, gcs, Frames, MAX_FRAME_LEN};
    use mavlink::dialects::common::{MavCmd, RADIO_STATUS_DATA};

    /// The key of the golden vectors: bytes 0, 1, ... 31.
    const KEY: [u8; KEY_LEN] = {
        let mut k = [0u8; KEY_LEN];
        let mut i = 0;
        while i < KEY_LEN {
            k[i] = i as u8;
            i += 1;
        }
        k
    };
    /// Timestamp and link id pymavlink signed the vectors with.
    const TS: u64 = 36_123_456_789_012;
    const LINK: u8 = 3;

    // From scripts/signing_vectors.py (pymavlink 2.4.x).
    #[rustfmt::skip]
    const PYMAVLINK_HEARTBEAT_UNSIGNED: [u8; 21] = [0xfd, 0x09, 0x00, 0x00, 0x07, 0xff, 0xbe, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x06, 0x08, 0x00, 0x04, 0x03, 0x7e, 0xfa];
    // From scripts/signing_vectors.py (pymavlink 2.4.x).
    #[rustfmt::skip]
    const PYMAVLINK_HEARTBEAT_SIGNED: [u8; 34] = [0xfd, 0x09, 0x01, 0x00, 0x07, 0xff, 0xbe, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x06, 0x08, 0x00, 0x04, 0x03, 0x99, 0x02, 0x03, 0x14, 0x5a, 0xcf, 0xa5, 0xda, 0x20, 0x0a, 0x3d, 0xc5, 0x5b, 0x8d, 0xb3];
    // From scripts/signing_vectors.py (pymavlink 2.4.x).
    #[rustfmt::skip]
    const PYMAVLINK_ARM_SIGNED: [u8; 57] = [0xfd, 0x20, 0x01, 0x00, 0x07, 0xff, 0xbe, 0x4c, 0x00, 0x00, 0x00, 0x00, 0x80, 0x3f, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x90, 0x01, 0x01, 0x01, 0xd2, 0x2c, 0x03, 0x15, 0x5a, 0xcf, 0xa5, 0xda, 0x20, 0x1f, 0x01, 0x23, 0x94, 0x26, 0x67];

    fn view(bytes: &[u8]) -> RawFrame<'_> {
        Frames::new(bytes).next().unwrap().unwrap()
    }

    fn on(key: &[u8; KEY_LEN], timestamp: u64) -> Signing {
        let mut s = Signing::new();
        assert!(s.set_key(key, timestamp));
        s
    }

    /// `msg` from the ground station, signed by `signer` on `link` (clock 0).
    fn signed(signer: &mut Signing, link: u8, msg: &MavMessage) -> std::vec::Vec<u8> {
        let raw = gcs::frame(0, msg);
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = raw.raw_bytes().len();
        buf[..n].copy_from_slice(raw.raw_bytes());
        let n = signer.sign(&mut buf, n, link, 0);
        buf[..n].to_vec()
    }

    fn arm() -> MavMessage {
        gcs::command_long(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            1,
            1,
        )
    }

    #[test]
    fn test_pymavlink_frames_are_accepted_and_ours_are_byte_identical() {
        // GIVEN our key and a clock at the vectors' time
        let mut s = on(&KEY, 0);
        // WHEN pymavlink's signed HEARTBEAT and arm command arrive
        // THEN both are accepted, and our timestamp follows theirs
        assert_eq!(
            s.check(&view(&PYMAVLINK_HEARTBEAT_SIGNED), TS),
            Verdict::Accept
        );
        assert_eq!(s.check(&view(&PYMAVLINK_ARM_SIGNED), TS), Verdict::Accept);
        assert_eq!(s.timestamp(), TS + 1);
        // AND the same HEARTBEAT signed by us at the same timestamp and link is the same bytes
        let mut ours = on(&KEY, TS - 1);
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = PYMAVLINK_HEARTBEAT_UNSIGNED.len();
        buf[..n].copy_from_slice(&PYMAVLINK_HEARTBEAT_UNSIGNED);
        let n = ours.sign(&mut buf, n, LINK, 0);
        assert_eq!(&buf[..n], &PYMAVLINK_HEARTBEAT_SIGNED[..]);
        // AND the wire view reads the block
        let f = view(&PYMAVLINK_HEARTBEAT_SIGNED);
        assert_eq!(f.incompat_flags, IFLAG_SIGNED);
        assert_eq!(
            f.signature().map(|b| (b[0], u48(&b[1..7]))),
            Some((LINK, TS))
        );
    }

    #[test]
    fn test_signed_frame_stripped_is_the_unsigned_frame() {
        let mut out = [0u8; MAX_FRAME_LEN];
        let n = strip_signature(&PYMAVLINK_HEARTBEAT_SIGNED, &mut out).unwrap();
        assert_eq!(&out[..n], &PYMAVLINK_HEARTBEAT_UNSIGNED[..]);
        assert_eq!(
            strip_signature(&PYMAVLINK_HEARTBEAT_UNSIGNED, &mut out),
            None
        );
        assert_eq!(
            strip_signature(&PYMAVLINK_HEARTBEAT_SIGNED[..30], &mut out),
            None
        );
    }

    #[test]
    fn test_off_accepts_everything_and_signs_nothing() {
        // GIVEN signing off
        let mut s = Signing::new();
        // THEN unsigned and signed frames (any key) are accepted, nothing counted
        assert_eq!(
            s.check(&view(&PYMAVLINK_HEARTBEAT_UNSIGNED), 0),
            Verdict::Accept
        );
        assert_eq!(s.check(&view(&PYMAVLINK_ARM_SIGNED), 0), Verdict::Accept);
        assert_eq!(s.counts(), SigningCounts::default());
        // AND sign leaves a frame as it is, and there is nothing to persist
        let mut buf = [0u8; MAX_FRAME_LEN];
        buf[..21].copy_from_slice(&PYMAVLINK_HEARTBEAT_UNSIGNED);
        assert_eq!(s.sign(&mut buf, 21, 0, 0), 21);
        assert_eq!(&buf[..21], &PYMAVLINK_HEARTBEAT_UNSIGNED[..]);
        assert!(s.record().is_none());
    }

    #[test]
    fn test_on_decision_table() {
        // GIVEN signing on with our key, and a key holder sending on link 0
        let mut s = on(&KEY, 0);
        let mut gcs_signer = on(&KEY, TS);
        let mut stranger = on(&[7; KEY_LEN], TS);
        let arm_ok = signed(&mut gcs_signer, 0, &arm());
        let arm_later = signed(&mut gcs_signer, 0, &arm());
        let arm_foreign = signed(&mut stranger, 0, &arm());
        let radio = MavMessage::RADIO_STATUS(RADIO_STATUS_DATA::default());
        let radio_unsigned = gcs::frame(0, &radio).raw_bytes().to_vec();
        let arm_unsigned = gcs::frame(0, &arm()).raw_bytes().to_vec();
        let mut arm_v1 = mavlink::MAVLinkV1MessageRaw::new();
        arm_v1.serialize_message(
            mavlink::MavHeader {
                system_id: 255,
                component_id: 190,
                sequence: 0,
            },
            &arm(),
        );
        let mut tampered = arm_ok.clone();
        tampered[12] ^= 0x40; // param1, CRC redone: only the signature can tell
        let crc_at = tampered.len() - 2 - SIGNATURE_LEN;
        let crc = mavlink::calculate_crc(&tampered[1..crc_at], extra_crc(&tampered));
        tampered[crc_at..crc_at + 2].copy_from_slice(&crc.to_le_bytes());
        let drop = Verdict::Drop;
        // WHEN each arrives, THEN:
        let cases: [(&str, &[u8], u64, Verdict); 9] = [
            ("unsigned", &arm_unsigned, TS, drop(DropReason::Unsigned)),
            (
                "MAVLink 1",
                arm_v1.raw_bytes(),
                TS,
                drop(DropReason::Unsigned),
            ),
            (
                "other key",
                &arm_foreign,
                TS,
                drop(DropReason::BadSignature),
            ),
            ("tampered", &tampered, TS, drop(DropReason::BadSignature)),
            ("allow-listed", &radio_unsigned, TS, Verdict::Accept),
            ("good", &arm_ok, TS, Verdict::Accept),
            ("replayed", &arm_ok, TS, drop(DropReason::Replay)),
            (
                "too old",
                &arm_later,
                TS + STALE_UNITS + 10,
                drop(DropReason::Stale),
            ),
            ("next", &arm_later, TS + 10, Verdict::Accept),
        ];
        for (what, bytes, clock, expect) in cases {
            assert_eq!(s.check(&view(bytes), clock), expect, "{what}");
        }
        // AND every drop is counted by its reason
        let c = s.counts();
        let want = SigningCounts {
            unsigned: 2,
            bad_signature: 2,
            replay: 1,
            stale: 1,
            allowed_unsigned: 1,
        };
        assert_eq!(c, want);
        assert_eq!(c.dropped(), 6);
    }

    #[test]
    fn test_forged_frame_with_a_late_timestamp_does_not_move_its_stream() {
        // GIVEN a forged frame (other key) claiming a timestamp far ahead
        let mut s = on(&KEY, 0);
        let mut forger = on(&[9; KEY_LEN], TS + 1_000_000);
        let mut gcs_signer = on(&KEY, TS);
        let forged = signed(&mut forger, 0, &arm());
        assert_eq!(
            s.check(&view(&forged), TS),
            Verdict::Drop(DropReason::BadSignature)
        );
        // WHEN the key holder's next frame arrives
        // THEN it is accepted: the stream and our timestamp were not moved
        let good = signed(&mut gcs_signer, 0, &arm());
        assert_eq!(s.check(&view(&good), TS), Verdict::Accept);
        assert!(s.timestamp() < TS + 1_000_000);
    }

    #[test]
    fn test_streams_are_per_link_and_resign_takes_the_next_timestamp() {
        // GIVEN one frame signed for link 0, then signed again for link 1
        let mut vehicle = on(&KEY, TS);
        let mut frame = signed(&mut vehicle, 0, &gcs::heartbeat());
        let first = frame.clone();
        assert!(vehicle.resign(&mut frame, 1, 0));
        let f0 = view(&first);
        let f1 = view(&frame);
        let (b0, b1) = (f0.signature().unwrap(), f1.signature().unwrap());
        assert_eq!((b0[0], b1[0]), (0, 1));
        assert_eq!(u48(&b1[1..7]), u48(&b0[1..7]) + 1);
        // THEN a receiver with the key accepts both: two streams, same system and component
        let mut gcs_side = on(&KEY, 0);
        assert_eq!(gcs_side.check(&f0, TS), Verdict::Accept);
        assert_eq!(gcs_side.check(&f1, TS), Verdict::Accept);
        // AND an unsigned or MAVLink 1 frame cannot be re-signed
        let mut unsigned = PYMAVLINK_HEARTBEAT_UNSIGNED;
        assert!(!vehicle.resign(&mut unsigned, 1, 0));
    }

    #[test]
    fn test_outgoing_timestamps_follow_the_clock_and_never_repeat() {
        let mut s = on(&KEY, 0);
        let ts = |s: &mut Signing, clock| {
            let f = signed(s, 0, &gcs::heartbeat());
            let mut buf = [0u8; MAX_FRAME_LEN];
            buf[..f.len()].copy_from_slice(&f);
            // re-sign with the given clock to read what it takes
            assert!(s.resign(&mut buf[..f.len()], 0, clock));
            u48(&buf[f.len() - 12..f.len() - 6])
        };
        assert_eq!(ts(&mut s, 1000), 1000);
        assert_eq!(ts(&mut s, 1000), 1002, "one past the last, clock behind");
        assert_eq!(ts(&mut s, 5000), 5000, "clock ahead");
    }

    #[test]
    fn test_full_stream_table_evicts_the_oldest() {
        let mut s = on(&KEY, 0);
        let mut signer = on(&KEY, TS);
        let frames: std::vec::Vec<_> = (0..=MAX_STREAMS as u8)
            .map(|link| signed(&mut signer, link, &gcs::heartbeat()))
            .collect();
        for f in &frames {
            assert_eq!(s.check(&view(f), TS), Verdict::Accept);
        }
        // The newest streams are still remembered: their frames again are replays.
        assert_eq!(
            s.check(&view(&frames[MAX_STREAMS]), TS),
            Verdict::Drop(DropReason::Replay)
        );
        assert_eq!(
            s.check(&view(&frames[1]), TS),
            Verdict::Drop(DropReason::Replay)
        );
    }

    #[test]
    fn test_zero_key_turns_signing_off() {
        let mut s = on(&KEY, 0);
        assert!(s.take_due());
        assert!(!s.set_key(&[0; KEY_LEN], 0));
        assert!(!s.is_on());
        assert!(s.take_due(), "the host must delete its copy");
        assert!(s.record().is_none());
        assert_eq!(
            s.check(&view(&PYMAVLINK_HEARTBEAT_UNSIGNED), 0),
            Verdict::Accept
        );
    }

    #[test]
    fn test_record_is_due_on_key_change_and_every_save_interval() {
        let mut s = on(&KEY, TS);
        assert!(s.take_due());
        assert!(!s.take_due());
        let mut signer = on(&KEY, TS + SAVE_EVERY_UNITS - 10);
        let f = signed(&mut signer, 0, &gcs::heartbeat());
        assert_eq!(s.check(&view(&f), 0), Verdict::Accept);
        assert!(!s.take_due(), "less than the interval");
        let f = signed(&mut signer, 0, &gcs::heartbeat());
        let mut signer2 = on(&KEY, TS + SAVE_EVERY_UNITS + 10);
        let g = signed(&mut signer2, 1, &gcs::heartbeat());
        assert_eq!(s.check(&view(&f), 0), Verdict::Accept);
        assert_eq!(s.check(&view(&g), 0), Verdict::Accept);
        assert!(s.take_due());
    }

    #[test]
    fn test_restored_record_keeps_key_and_streams_and_closes_replays() {
        // GIVEN a vehicle that accepted a frame, saved, and restarted a second later
        let mut before = on(&KEY, 0);
        let mut gcs_signer = on(&KEY, TS);
        let f = signed(&mut gcs_signer, 0, &arm());
        assert_eq!(before.check(&view(&f), TS), Verdict::Accept);
        let record = before.record().unwrap();
        let mut after = Signing::new();
        after.restore(&record, TS + 100_000).unwrap();
        // THEN it signs and checks with the key, its timestamp past the margin
        assert!(after.is_on());
        assert!(after.timestamp() >= TS + RESTORE_MARGIN_UNITS);
        // AND the frame replayed is refused (its stream was restored)
        assert_eq!(
            after.check(&view(&f), TS),
            Verdict::Drop(DropReason::Replay)
        );
        // AND a frame sent just before the restart on a stream not yet seen is stale
        let g = signed(&mut gcs_signer, 5, &arm());
        assert_eq!(after.check(&view(&g), TS), Verdict::Drop(DropReason::Stale));
        // AND the record is due again at once (a crash now must not reuse the old timestamp)
        assert!(after.take_due());
        // AND the key holder's live frames are accepted once it follows our timestamp
        let mut live = on(&KEY, after.timestamp());
        let h = signed(&mut live, 0, &arm());
        assert_eq!(after.check(&view(&h), TS), Verdict::Accept);
    }

    #[test]
    fn test_damaged_record_is_refused_and_changes_nothing() {
        let record = on(&KEY, TS).record().unwrap();
        let mut s = Signing::new();
        assert_eq!(
            s.restore(&record[..RECORD_LEN - 1], 0),
            Err(RecordError::Length)
        );
        let mut bad = record;
        bad[0] ^= 1;
        assert_eq!(s.restore(&bad, 0), Err(RecordError::Magic));
        for i in 4..RECORD_LEN {
            let mut bad = record;
            bad[i] ^= 0x10;
            assert_eq!(s.restore(&bad, 0), Err(RecordError::Check), "byte {i}");
        }
        assert!(!s.is_on());
        assert!(s.restore(&record, 0).is_ok());
    }

    #[test]
    fn test_timestamp_of_unix_time() {
        assert_eq!(timestamp_of_unix_us(0), 0);
        assert_eq!(timestamp_of_unix_us(EPOCH_2015_UNIX_S * 1_000_000), 0);
        assert_eq!(
            timestamp_of_unix_us(EPOCH_2015_UNIX_S * 1_000_000 + 1_000_000),
            100_000
        );
    }

    #[test]
    fn test_debug_never_shows_the_key() {
        let s = on(&[0xAB; KEY_LEN], 0);
        let text = std::format!("{s:?}");
        assert!(
            !text.contains("171") && !text.to_lowercase().contains("ab, "),
            "{text}"
        );
        let _ = wire::MAX_FRAME_LEN;
    }
}
