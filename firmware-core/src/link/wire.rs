//! MAVLink bytes: split an untrusted datagram into checked frames, and encode outgoing frames.
//!
//! A datagram may hold zero or more MAVLink 1 or 2 frames and anything else. [`Frames`] walks it
//! and yields each frame whose length and CRC check out ([`RawFrame`], a view into the datagram),
//! or a [`WireError`] for what could not be read; it resynchronises on the next start byte, so a
//! corrupt frame never hides a good one behind it. Nothing here panics on any input.
//!
//! [`encode_frame`] builds a whole frame from its parts, and [`gcs`] (host builds and tests) the
//! messages a ground station sends: the shared frame helpers of the tests on both sides of the
//! link (firmware-core's and the host's).

use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message};

/// MAVLink 1 start byte.
pub const STX_V1: u8 = 0xFE;
/// MAVLink 2 start byte.
pub const STX_V2: u8 = 0xFD;
/// Largest MAVLink 2 frame [bytes] (header, 255 payload bytes, CRC, signature).
pub const MAX_FRAME_LEN: usize = 280;
/// MAVLink 2 incompatibility flag: the frame carries a 13-byte signature.
pub const IFLAG_SIGNED: u8 = 0x01;
/// MAVLink 2 header bytes after STX (len, incompat, compat, seq, sysid, compid, msgid[3]).
pub const V2_HEADER: usize = 9;
/// MAVLink 1 header bytes after STX (len, seq, sysid, compid, msgid).
const V1_HEADER: usize = 5;
/// Signature trailer of a signed MAVLink 2 frame [bytes]: link id, 48-bit timestamp, 48-bit
/// signature (see [`super::signing`]).
pub const SIGNATURE_LEN: usize = 13;

/// Why bytes of a datagram were not a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireError {
    /// Bytes before the next start byte that belong to no frame.
    Garbage,
    /// A start byte whose frame runs past the end of the datagram.
    Truncated,
    /// A complete frame whose checksum does not match (also: a message id we do not know, whose
    /// CRC_EXTRA we cannot check).
    BadCrc,
    /// A MAVLink 2 frame with incompatibility flags we do not understand (must be dropped).
    UnsupportedFlags,
}

/// One checked frame: header fields and the payload bytes, borrowed from the datagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawFrame<'a> {
    /// Wire version.
    pub version: MavlinkVersion,
    /// Sequence number.
    pub seq: u8,
    /// Sender system id.
    pub sysid: u8,
    /// Sender component id.
    pub compid: u8,
    /// Message id.
    pub msgid: u32,
    /// Payload (MAVLink 2 may be truncated of trailing zeros; the parser zero-extends).
    pub payload: &'a [u8],
    /// MAVLink 2 incompatibility flags (0 for MAVLink 1): [`IFLAG_SIGNED`] or nothing.
    pub incompat_flags: u8,
    /// The whole frame, start byte to the end of the CRC or of the signature block.
    pub bytes: &'a [u8],
}

impl<'a> RawFrame<'a> {
    /// Decode the payload into a typed message of the common dialect.
    pub fn parse(&self) -> Result<MavMessage, mavlink::error::ParserError> {
        MavMessage::parse(self.version, self.msgid, self.payload)
    }

    /// Payload byte `i`, zero past the (possibly truncated) end.
    pub fn byte(&self, i: usize) -> u8 {
        self.payload.get(i).copied().unwrap_or(0)
    }

    /// The 13-byte signature block of a signed MAVLink 2 frame (link id, timestamp, signature).
    pub fn signature(&self) -> Option<&'a [u8]> {
        if self.incompat_flags & IFLAG_SIGNED == 0 {
            return None;
        }
        self.bytes
            .len()
            .checked_sub(SIGNATURE_LEN)
            .map(|at| &self.bytes[at..])
    }
}

/// Iterator over the frames of one datagram.
#[derive(Clone, Debug)]
pub struct Frames<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Frames<'a> {
    /// Walk `datagram` from its first byte.
    pub fn new(datagram: &'a [u8]) -> Self {
        Self {
            buf: datagram,
            pos: 0,
        }
    }

    /// Offset of the next byte to read. After an `Ok` frame it is where that frame ends, and the
    /// frame began at the offset before that call: callers that need a frame's bytes (the host's
    /// tlog) take `datagram[before..after]`.
    pub fn offset(&self) -> usize {
        self.pos
    }

    fn try_frame(&self, start: usize) -> Result<(RawFrame<'a>, usize), WireError> {
        let buf = self.buf;
        let stx = buf[start];
        let len = *buf.get(start + 1).ok_or(WireError::Truncated)? as usize;
        if stx == STX_V2 {
            let incompat = *buf.get(start + 2).ok_or(WireError::Truncated)?;
            if incompat & !IFLAG_SIGNED != 0 {
                return Err(WireError::UnsupportedFlags);
            }
            let sig = if incompat & IFLAG_SIGNED != 0 {
                SIGNATURE_LEN
            } else {
                0
            };
            let crc_at = start + 1 + V2_HEADER + len;
            let end = crc_at + 2 + sig;
            if end > buf.len() {
                return Err(WireError::Truncated);
            }
            let msgid = u32::from_le_bytes([buf[start + 7], buf[start + 8], buf[start + 9], 0]);
            let crc = u16::from_le_bytes([buf[crc_at], buf[crc_at + 1]]);
            let extra = MavMessage::extra_crc(msgid);
            if crc != mavlink::calculate_crc(&buf[start + 1..crc_at], extra) {
                return Err(WireError::BadCrc);
            }
            let frame = RawFrame {
                version: MavlinkVersion::V2,
                seq: buf[start + 4],
                sysid: buf[start + 5],
                compid: buf[start + 6],
                msgid,
                payload: &buf[start + 1 + V2_HEADER..crc_at],
                incompat_flags: incompat,
                bytes: &buf[start..end],
            };
            Ok((frame, end))
        } else {
            let crc_at = start + 1 + V1_HEADER + len;
            let end = crc_at + 2;
            if end > buf.len() {
                return Err(WireError::Truncated);
            }
            let msgid = buf[start + 5] as u32;
            let crc = u16::from_le_bytes([buf[crc_at], buf[crc_at + 1]]);
            let extra = MavMessage::extra_crc(msgid);
            if crc != mavlink::calculate_crc(&buf[start + 1..crc_at], extra) {
                return Err(WireError::BadCrc);
            }
            let frame = RawFrame {
                version: MavlinkVersion::V1,
                seq: buf[start + 2],
                sysid: buf[start + 3],
                compid: buf[start + 4],
                msgid,
                payload: &buf[start + 1 + V1_HEADER..crc_at],
                incompat_flags: 0,
                bytes: &buf[start..end],
            };
            Ok((frame, end))
        }
    }
}

impl<'a> Iterator for Frames<'a> {
    type Item = Result<RawFrame<'a>, WireError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.pos >= self.buf.len() {
            return None;
        }
        let rest = &self.buf[self.pos..];
        match rest.iter().position(|&b| b == STX_V1 || b == STX_V2) {
            None => {
                self.pos = self.buf.len();
                Some(Err(WireError::Garbage))
            }
            Some(0) => {
                let start = self.pos;
                match self.try_frame(start) {
                    Ok((frame, end)) => {
                        self.pos = end;
                        Some(Ok(frame))
                    }
                    Err(e) => {
                        // Resynchronise on the next start byte after this one.
                        self.pos = start + 1;
                        Some(Err(e))
                    }
                }
            }
            Some(skip) => {
                self.pos += skip;
                Some(Err(WireError::Garbage))
            }
        }
    }
}

/// Encode `msg` as a MAVLink 2 frame from `header`.
pub fn encode(header: MavHeader, msg: &MavMessage) -> MAVLinkV2MessageRaw {
    let mut raw = MAVLinkV2MessageRaw::new();
    raw.serialize_message(header, msg);
    raw
}

/// Encode `msg` as a MAVLink 2 frame from `sysid`/`compid` with sequence number `seq` (tests,
/// tools; the autopilot numbers its own frames in its outbox).
pub fn encode_frame(msg: &MavMessage, sysid: u8, compid: u8, seq: u8) -> MAVLinkV2MessageRaw {
    encode(
        MavHeader {
            system_id: sysid as u32,
            component_id: compid,
            sequence: seq,
        },
        msg,
    )
}

/// Encode a MAVLink 2 frame from raw parts, for payloads the typed dialect cannot express (an
/// acknowledgement of a command id the dialect does not know). `payload` longer than 255 bytes
/// is cut; trailing zeros are removed as MAVLink 2 requires.
pub fn encode_raw(
    header: MavHeader,
    msgid: u32,
    payload: &[u8],
    extra_crc: u8,
) -> MAVLinkV2MessageRaw {
    let mut bytes = [0u8; mavlink::consts::MAX_FRAME_SIZE];
    let mut len = payload.len().min(255);
    while len > 1 && payload[len - 1] == 0 {
        len -= 1;
    }
    let id = msgid.to_le_bytes();
    bytes[0] = STX_V2;
    bytes[1] = len as u8;
    bytes[2] = 0;
    bytes[3] = 0;
    bytes[4] = header.sequence;
    bytes[5] = header.system_id as u8;
    bytes[6] = header.component_id;
    bytes[7] = id[0];
    bytes[8] = id[1];
    bytes[9] = id[2];
    bytes[10..10 + len].copy_from_slice(&payload[..len]);
    let crc = mavlink::calculate_crc(&bytes[1..10 + len], extra_crc);
    bytes[10 + len..12 + len].copy_from_slice(&crc.to_le_bytes());
    MAVLinkV2MessageRaw::from_bytes_unparsed(bytes)
}

/// Messages a ground station sends, for the tests of both crates (and host tools): a GCS
/// HEARTBEAT and COMMAND_LONG, as sysid [`gcs::SYSTEM_ID`] / compid [`gcs::COMPONENT_ID`].
#[cfg(any(test, feature = "std"))]
pub mod gcs {
    use mavlink::dialects::common::{
        MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavState, MavType, COMMAND_LONG_DATA,
        HEARTBEAT_DATA,
    };

    /// The system id ground stations use by convention.
    pub const SYSTEM_ID: u8 = 255;
    /// MAV_COMP_ID_MISSIONPLANNER, the component id of QGroundControl and pymavlink.
    pub const COMPONENT_ID: u8 = 190;

    /// A ground station's HEARTBEAT (MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID: what link health
    /// counts as a ground station).
    pub fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    /// COMMAND_LONG `command` with params 1..7 `p`, to `target_system`/`target_component`.
    pub fn command_long(
        command: MavCmd,
        p: [f32; 7],
        target_system: u8,
        target_component: u8,
    ) -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system,
            target_component,
            confirmation: 0,
        })
    }

    /// A MAVLink 2 frame of `msg` from this ground station with sequence number `seq`
    /// (`.raw_bytes()` is the datagram).
    pub fn frame(seq: u8, msg: &MavMessage) -> mavlink::MAVLinkV2MessageRaw {
        super::encode_frame(msg, SYSTEM_ID, COMPONENT_ID, seq)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA};
    use std::vec::Vec;

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0x0403_0000,
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn hdr() -> MavHeader {
        MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 7,
        }
    }

    #[test]
    fn test_datagram_two_frames_with_garbage_between() {
        let a = encode(hdr(), &heartbeat());
        let mut dgram = Vec::new();
        dgram.extend_from_slice(a.raw_bytes());
        dgram.extend_from_slice(&[1, 2, 3]);
        dgram.extend_from_slice(a.raw_bytes());
        let items: Vec<_> = Frames::new(&dgram).collect();
        assert_eq!(items.len(), 3);
        let f = items[0].unwrap();
        assert_eq!((f.sysid, f.compid, f.seq, f.msgid), (255, 190, 7, 0));
        assert_eq!(f.parse().unwrap(), heartbeat());
        assert_eq!(items[1], Err(WireError::Garbage));
        assert!(items[2].is_ok());
    }

    #[test]
    fn test_datagram_bad_crc_then_good_frame() {
        let a = encode(hdr(), &heartbeat());
        let mut bad = Vec::from(a.raw_bytes());
        let n = bad.len();
        bad[n - 1] ^= 0xFF;
        bad.extend_from_slice(a.raw_bytes());
        let items: Vec<_> = Frames::new(&bad).collect();
        assert_eq!(items[0], Err(WireError::BadCrc));
        assert!(items.iter().any(|r| r.is_ok()), "{items:?}");
    }

    #[test]
    fn test_datagram_every_truncation_is_refused() {
        let a = encode(hdr(), &heartbeat());
        let bytes = a.raw_bytes();
        for cut in 0..bytes.len() {
            assert!(
                Frames::new(&bytes[..cut]).all(|r| r.is_err()),
                "cut at {cut}"
            );
        }
    }

    #[test]
    fn test_datagram_mavlink1_frame_is_read() {
        let mut raw = mavlink::MAVLinkV1MessageRaw::new();
        raw.serialize_message(hdr(), &heartbeat());
        let items: Vec<_> = Frames::new(raw.raw_bytes()).collect();
        assert_eq!(items.len(), 1);
        let f = items[0].unwrap();
        assert_eq!(f.version, MavlinkVersion::V1);
        assert_eq!(f.parse().unwrap(), heartbeat());
    }

    /// xorshift64: a seeded, reproducible source of test bytes.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }

        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }

        /// Random bytes, one in seven a MAVLink 2 start byte.
        fn bytes(&mut self, n: usize) -> Vec<u8> {
            (0..n)
                .map(|_| match self.next() {
                    x if x.is_multiple_of(7) => STX_V2,
                    x => x as u8,
                })
                .collect()
        }
    }

    /// Messages of the dialect the random frames are made of.
    const IDS: [u32; 10] = [0, 1, 11, 20, 23, 39, 73, 76, 84, 253];

    /// A canonical frame of a random message (random payload parsed, then encoded as MAVLink 2
    /// or 1), or None when the payload is not a valid message.
    fn random_frame(rng: &mut Rng, seq: u8) -> Option<Vec<u8>> {
        let id = IDS[rng.below(IDS.len())];
        let len = 1 + rng.below(60);
        let payload = rng.bytes(len);
        let msg = MavMessage::parse(MavlinkVersion::V2, id, &payload).ok()?;
        let h = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: seq,
        };
        Some(if rng.below(4) == 0 {
            let mut raw = mavlink::MAVLinkV1MessageRaw::new();
            raw.serialize_message(h, &msg);
            Vec::from(raw.raw_bytes())
        } else {
            Vec::from(encode(h, &msg).raw_bytes())
        })
    }

    /// An independent check of a frame's bytes: start byte, length, CRC, and the view's fields.
    fn check_frame(bytes: &[u8], f: &RawFrame<'_>) -> Result<(), std::string::String> {
        let len = bytes[1] as usize;
        let (header, msgid, seq, sys, comp, sig) = match bytes[0] {
            STX_V2 => {
                let sig = if bytes[2] & IFLAG_SIGNED != 0 { 13 } else { 0 };
                let id = u32::from_le_bytes([bytes[7], bytes[8], bytes[9], 0]);
                (10, id, bytes[4], bytes[5], bytes[6], sig)
            }
            STX_V1 => (6, bytes[5] as u32, bytes[2], bytes[3], bytes[4], 0),
            b => return Err(std::format!("start byte {b:#x}")),
        };
        if bytes.len() != header + len + 2 + sig {
            return Err(std::format!("{} bytes, length {len}", bytes.len()));
        }
        let crc = u16::from_le_bytes([bytes[header + len], bytes[header + len + 1]]);
        if crc != mavlink::calculate_crc(&bytes[1..header + len], MavMessage::extra_crc(msgid)) {
            return Err("CRC".into());
        }
        if (f.msgid, f.seq, f.sysid, f.compid) != (msgid, seq, sys, comp)
            || f.payload != &bytes[header..header + len]
            || f.bytes != bytes
            || (sig != 0) != f.signature().is_some()
        {
            return Err(std::format!("view {f:?}"));
        }
        Ok(())
    }

    #[test]
    fn test_datagram_random_mix_every_frame_checks_out_and_every_byte_is_accounted() {
        // Datagrams of random pieces: garbage biased to start bytes, canonical frames of random
        // messages (MAVLink 2 and 1), and such frames corrupted (a flipped byte) or cut short.
        let mut rng = Rng(0x1234_5678_9ABC_DEF1);
        let (mut frames_seen, mut intact_put) = (0, 0);
        for round in 0..3000 {
            let mut dgram = Vec::new();
            let mut intact: Vec<(usize, Vec<u8>)> = Vec::new();
            for piece in 0..1 + rng.below(6) {
                match rng.below(4) {
                    0 => {
                        let n = rng.below(40);
                        dgram.extend(rng.bytes(n));
                    }
                    1 | 2 => {
                        if let Some(mut f) = random_frame(&mut rng, (round + piece) as u8) {
                            if rng.below(3) == 0 {
                                let n = f.len();
                                if rng.below(2) == 0 {
                                    f[1 + rng.below(n - 1)] ^= 1 << rng.below(8);
                                } else {
                                    f.truncate(rng.below(n));
                                }
                            } else {
                                intact.push((dgram.len(), f.clone()));
                            }
                            dgram.extend(f);
                        }
                    }
                    _ => dgram.extend(rng.bytes(3)),
                }
            }
            let mut walk = Frames::new(&dgram);
            let mut at = 0;
            let mut found = Vec::new();
            while let Some(item) = walk.next() {
                let end = walk.offset();
                // Every item consumes bytes, right after the previous one.
                assert!(end > at, "round {round}: no progress at {at}");
                if let Ok(f) = item {
                    let bytes = &dgram[at..end];
                    check_frame(bytes, &f)
                        .unwrap_or_else(|e| panic!("round {round}: frame at {at}: {e}"));
                    // A parsed frame re-encodes to a frame that parses to the same message (its
                    // encoding again the same bytes: NaN fields compare unequal).
                    if let Ok(msg) = f.parse() {
                        let h = MavHeader {
                            system_id: f.sysid as u32,
                            component_id: f.compid,
                            sequence: f.seq,
                        };
                        let again = encode(h, &msg);
                        let back = Frames::new(again.raw_bytes()).next().unwrap().unwrap();
                        let back = encode(h, &back.parse().unwrap());
                        assert_eq!(back.raw_bytes(), again.raw_bytes(), "round {round}");
                    }
                    found.push((at, Vec::from(bytes)));
                    frames_seen += 1;
                }
                at = end;
            }
            // Frames and dropped bytes account for the whole datagram.
            assert_eq!(at, dgram.len(), "round {round}");
            // A corrupt frame or garbage never hides a good one behind it, and a canonical
            // frame re-encoded from what it parses to is the same bytes.
            for (offset, bytes) in &intact {
                assert!(
                    found.iter().any(|(o, b)| o == offset && b == bytes),
                    "round {round}: frame at {offset} not found in {found:?}"
                );
                let f = Frames::new(bytes).next().unwrap().unwrap();
                let h = MavHeader {
                    system_id: f.sysid as u32,
                    component_id: f.compid,
                    sequence: f.seq,
                };
                let msg = f.parse().unwrap();
                if f.version == MavlinkVersion::V2 {
                    assert_eq!(encode(h, &msg).raw_bytes(), &bytes[..], "round {round}");
                }
                intact_put += 1;
            }
        }
        // The mix really exercised the checks.
        assert!(
            intact_put > 1000 && frames_seen >= intact_put,
            "{intact_put} {frames_seen}"
        );
    }

    #[test]
    fn test_encode_raw_matches_typed_encoder() {
        let typed = encode(hdr(), &heartbeat());
        let payload = &typed.raw_bytes()[10..10 + typed.payload_length() as usize];
        let raw = encode_raw(hdr(), 0, payload, MavMessage::extra_crc(0));
        assert_eq!(raw.raw_bytes(), typed.raw_bytes());
    }
}
