//! MAVLink bytes: split an untrusted datagram into checked frames, and encode outgoing frames.
//!
//! A datagram may hold zero or more MAVLink 1 or 2 frames and anything else. [`Frames`] walks it
//! and yields each frame whose length and CRC check out ([`RawFrame`], a view into the datagram),
//! or a [`WireError`] for what could not be read; it resynchronises on the next start byte, so a
//! corrupt frame never hides a good one behind it. Nothing here panics on any input.

use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message};

/// MAVLink 1 start byte.
pub const STX_V1: u8 = 0xFE;
/// MAVLink 2 start byte.
pub const STX_V2: u8 = 0xFD;
/// Largest MAVLink 2 frame [bytes] (header, 255 payload bytes, CRC, signature).
pub const MAX_FRAME_LEN: usize = 280;
/// MAVLink 2 incompatibility flag: the frame carries a 13-byte signature.
const IFLAG_SIGNED: u8 = 0x01;
/// MAVLink 2 header bytes after STX (len, incompat, compat, seq, sysid, compid, msgid[3]).
const V2_HEADER: usize = 9;
/// MAVLink 1 header bytes after STX (len, seq, sysid, compid, msgid).
const V1_HEADER: usize = 5;
/// Signature trailer of a signed MAVLink 2 frame [bytes].
const SIGNATURE_LEN: usize = 13;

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
}

impl RawFrame<'_> {
    /// Decode the payload into a typed message of the common dialect.
    pub fn parse(&self) -> Result<MavMessage, mavlink::error::ParserError> {
        MavMessage::parse(self.version, self.msgid, self.payload)
    }

    /// Payload byte `i`, zero past the (possibly truncated) end.
    pub fn byte(&self, i: usize) -> u8 {
        self.payload.get(i).copied().unwrap_or(0)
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

    #[test]
    fn test_datagram_random_bytes_never_panic() {
        // A deterministic pseudo-random walk over many byte patterns, biased to start bytes.
        let mut x: u32 = 0x1234_5678;
        for _ in 0..2000 {
            let mut buf = [0u8; 64];
            for b in buf.iter_mut() {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                *b = if x.is_multiple_of(7) { STX_V2 } else { x as u8 };
            }
            for f in Frames::new(&buf).flatten() {
                let _ = f.parse();
            }
        }
    }

    #[test]
    fn test_encode_raw_matches_typed_encoder() {
        let typed = encode(hdr(), &heartbeat());
        let payload = &typed.raw_bytes()[10..10 + typed.payload_length() as usize];
        let raw = encode_raw(hdr(), 0, payload, MavMessage::extra_crc(0));
        assert_eq!(raw.raw_bytes(), typed.raw_bytes());
    }
}
