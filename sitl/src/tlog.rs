//! The MAVLink telemetry log (`.tlog`), pymavlink's format: for each frame, an 8-byte big-endian
//! u64 of unix-epoch microseconds, then the raw frame bytes. No file header, no framing beyond the
//! MAVLink frame's own length. `mavlogdump.py`, MAVProxy and QGroundControl read it.
//!
//! The host stamps each frame with `unix_time_at_boot_us + simulated time`, so a tlog of a run at
//! `--speedup 20` reads as if it had been recorded in real time.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// MAVLink 2 start-of-frame marker.
const STX_V2: u8 = 0xFD;
/// MAVLink 1 start-of-frame marker.
const STX_V1: u8 = 0xFE;
/// MAVLink 2 incompatibility flag: the frame carries a 13-byte signature.
const IFLAG_SIGNED: u8 = 0x01;

/// Appends timestamped frames to a tlog.
pub struct TlogWriter<W: Write> {
    out: BufWriter<W>,
    frames: u64,
}

impl TlogWriter<File> {
    /// Create (truncate) the tlog at `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(Self::new(File::create(path)?))
    }
}

impl<W: Write> TlogWriter<W> {
    /// A writer over any byte sink.
    pub fn new(out: W) -> Self {
        Self {
            out: BufWriter::with_capacity(64 * 1024, out),
            frames: 0,
        }
    }

    /// Append one frame stamped `unix_time_us` (unix-epoch microseconds).
    pub fn write_frame(&mut self, unix_time_us: u64, frame: &[u8]) -> io::Result<()> {
        self.out.write_all(&unix_time_us.to_be_bytes())?;
        self.out.write_all(frame)?;
        self.frames += 1;
        Ok(())
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> u64 {
        self.frames
    }

    /// Push buffered records to the sink.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Flush and return the sink.
    pub fn into_inner(self) -> io::Result<W> {
        self.out.into_inner().map_err(|e| e.into_error())
    }
}

/// Length of the MAVLink frame that starts at `bytes[0]`, from its header alone (no CRC check);
/// `None` if `bytes` does not start with a marker or is shorter than the header says.
pub fn frame_len(bytes: &[u8]) -> Option<usize> {
    let len = match *bytes.first()? {
        STX_V2 => {
            let payload = *bytes.get(1)? as usize;
            let signed = bytes.get(2)? & IFLAG_SIGNED != 0;
            10 + payload + 2 + if signed { 13 } else { 0 }
        }
        STX_V1 => 6 + *bytes.get(1)? as usize + 2,
        _ => return None,
    };
    (bytes.len() >= len).then_some(len)
}

/// The CRC-valid frames of the common dialect in one received datagram, in order, skipping any
/// bytes that are not part of one. Used to log incoming traffic frame by frame (a datagram may
/// hold several frames, or garbage); what the firmware is handed is the datagram unchanged.
pub fn valid_frames(datagram: &[u8]) -> Vec<Vec<u8>> {
    let mut reader = mavlink::MavlinkReader::new(datagram);
    let mut frames = Vec::new();
    // The reader resynchronises past garbage and bad CRCs; it ends with an EOF error.
    while let Ok(raw) = reader.read_any_raw_message::<mavlink::dialects::common::MavMessage>() {
        frames.push(raw_bytes(&raw).to_vec());
    }
    frames
}

fn raw_bytes(raw: &mavlink::MAVLinkMessageRaw) -> &[u8] {
    match raw {
        mavlink::MAVLinkMessageRaw::V1(m) => m.raw_bytes(),
        mavlink::MAVLinkMessageRaw::V2(m) => m.raw_bytes(),
    }
}

/// One record of a tlog: its timestamp and frame bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TlogRecord<'a> {
    /// Unix-epoch microseconds.
    pub unix_time_us: u64,
    /// The raw MAVLink frame.
    pub frame: &'a [u8],
}

/// Iterate the records of a tlog held in memory; stops at the first record that is truncated or
/// does not start with a MAVLink marker (a log cut short by a crash ends cleanly).
pub fn records(bytes: &[u8]) -> impl Iterator<Item = TlogRecord<'_>> {
    let mut rest = bytes;
    std::iter::from_fn(move || {
        let (stamp, tail) = rest.split_first_chunk::<8>()?;
        let len = frame_len(tail)?;
        let (frame, next) = tail.split_at(len);
        rest = next;
        Some(TlogRecord {
            unix_time_us: u64::from_be_bytes(*stamp),
            frame,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{MavAutopilot, MavMessage, MavModeFlag, MavState, MavType};

    fn heartbeat_frame(seq: u8) -> Vec<u8> {
        let mut out = Vec::new();
        let header = mavlink::MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: seq,
        };
        let msg = MavMessage::HEARTBEAT(mavlink::dialects::common::HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        });
        mavlink::write_v2_msg(&mut out, header, &msg).unwrap();
        out
    }

    #[test]
    fn test_writer_records_round_trip() {
        let a = heartbeat_frame(1);
        let b = heartbeat_frame(2);
        let mut w = TlogWriter::new(Vec::new());
        w.write_frame(1_700_000_000_000_000, &a).unwrap();
        w.write_frame(1_700_000_000_001_000, &b).unwrap();
        assert_eq!(w.frames_written(), 2);
        let bytes = w.into_inner().unwrap();
        assert_eq!(bytes.len(), 16 + a.len() + b.len());
        // Big-endian stamp first, then the frame unchanged.
        assert_eq!(&bytes[..8], &1_700_000_000_000_000u64.to_be_bytes());
        let recs: Vec<_> = records(&bytes).collect();
        assert_eq!(recs.len(), 2);
        assert_eq!(recs[0].frame, &a[..]);
        assert_eq!(recs[1].unix_time_us, 1_700_000_000_001_000);
        assert_eq!(recs[1].frame, &b[..]);
    }

    #[test]
    fn test_records_truncated_tail_ends_cleanly() {
        let a = heartbeat_frame(1);
        let mut w = TlogWriter::new(Vec::new());
        w.write_frame(5, &a).unwrap();
        w.write_frame(6, &a).unwrap();
        let mut bytes = w.into_inner().unwrap();
        bytes.truncate(bytes.len() - 3);
        assert_eq!(records(&bytes).count(), 1);
    }

    #[test]
    fn test_valid_frames_skips_garbage_and_bad_crc() {
        let good = heartbeat_frame(7);
        let mut bad_crc = heartbeat_frame(8);
        let last = bad_crc.len() - 1;
        bad_crc[last] ^= 0xFF;
        let mut datagram = vec![0x00, 0xFD, 0x03, 0x55];
        datagram.extend_from_slice(&bad_crc);
        datagram.extend_from_slice(&good);
        datagram.extend_from_slice(&good[..5]); // truncated frame at the end
        let frames = valid_frames(&datagram);
        assert_eq!(frames, vec![good]);
        assert!(valid_frames(&[]).is_empty());
        assert!(valid_frames(&[0xFD; 300]).is_empty());
    }

    #[test]
    fn test_frame_len_from_header() {
        let f = heartbeat_frame(0);
        assert_eq!(frame_len(&f), Some(f.len()));
        assert_eq!(frame_len(&f[..f.len() - 1]), None);
        assert_eq!(frame_len(&[0x42, 0, 0]), None);
        assert_eq!(frame_len(&[]), None);
    }
}
