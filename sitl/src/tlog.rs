//! The MAVLink telemetry log (`.tlog`), pymavlink's format: for each frame, an 8-byte big-endian
//! u64 of unix-epoch microseconds, then the raw frame bytes. No file header, no framing beyond the
//! MAVLink frame's own length. `mavlogdump.py`, MAVProxy and QGroundControl read it.
//!
//! The host stamps each frame with `unix_time_at_boot_us + simulated time`, so a tlog of a run at
//! `--speedup 20` reads as if it had been recorded in real time. Frames are found in datagrams and
//! in logs by the firmware's own parser, `firmware_core::link::wire`. With MAVLink 2 signing, the
//! log holds no secrets: SETUP_SIGNING frames are left out, signatures removed.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use firmware_core::link::signing::strip_signature;
use firmware_core::link::wire::{Frames, MAX_FRAME_LEN, STX_V2};

/// SETUP_SIGNING's message id: never logged.
const SETUP_SIGNING_ID: u32 = 256;

/// True when `frame` is a MAVLink 2 SETUP_SIGNING frame (by its header).
fn is_setup_signing(frame: &[u8]) -> bool {
    frame.len() >= 10
        && frame[0] == STX_V2
        && u32::from_le_bytes([frame[7], frame[8], frame[9], 0]) == SETUP_SIGNING_ID
}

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

    /// Append one frame stamped `unix_time_us` (unix-epoch microseconds), as MAVLink's signing
    /// rules ask of logs: a SETUP_SIGNING frame (it carries the secret key) is left out, and a
    /// signed frame is written without its signature block.
    pub fn write_frame(&mut self, unix_time_us: u64, frame: &[u8]) -> io::Result<()> {
        if is_setup_signing(frame) {
            return Ok(());
        }
        let mut unsigned = [0u8; MAX_FRAME_LEN];
        let frame = match strip_signature(frame, &mut unsigned) {
            Some(n) => &unsigned[..n],
            None => frame,
        };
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

/// The CRC-valid frames of one received datagram, in order, as slices of it: exactly the frames
/// the firmware's link layer reads from it ([`firmware_core::link::wire::Frames`], the one frame
/// parser), so the log holds what the vehicle heard. Bytes that belong to no such frame (garbage,
/// truncated or corrupt frames, unsupported flags) are skipped; what the firmware is handed is
/// the datagram unchanged.
pub fn frames(datagram: &[u8]) -> impl Iterator<Item = &[u8]> + '_ {
    let mut walk = Frames::new(datagram);
    std::iter::from_fn(move || loop {
        let start = walk.offset();
        if walk.next()?.is_ok() {
            return Some(&datagram[start..walk.offset()]);
        }
    })
}

/// [`frames`], copied out: the frames of a datagram to log, in order.
pub fn valid_frames(datagram: &[u8]) -> Vec<Vec<u8>> {
    frames(datagram).map(<[u8]>::to_vec).collect()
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
/// whose bytes after the stamp are not a CRC-valid frame (a log cut short by a crash ends
/// cleanly). Frames are read by [`firmware_core::link::wire::Frames`], as [`frames`] logs them.
pub fn records(bytes: &[u8]) -> impl Iterator<Item = TlogRecord<'_>> {
    let mut rest = bytes;
    std::iter::from_fn(move || {
        let (stamp, tail) = rest.split_first_chunk::<8>()?;
        let mut walk = Frames::new(tail);
        // A record's frame starts right after its stamp: anything else is `Err` here.
        walk.next()?.ok()?;
        let (frame, next) = tail.split_at(walk.offset());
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
    fn test_signed_frames_are_logged_unsigned_and_setup_signing_not_at_all() {
        use firmware_core::link::signing::Signing;
        // GIVEN a signed HEARTBEAT and a SETUP_SIGNING carrying a key
        let a = heartbeat_frame(1);
        let mut signer = Signing::new();
        signer.set_key(&[0x42; 32], 0);
        let mut buf = [0u8; MAX_FRAME_LEN];
        buf[..a.len()].copy_from_slice(&a);
        let n = signer.sign(&mut buf, a.len(), 0, 0);
        assert_eq!(n, a.len() + 13);
        let setup = MavMessage::SETUP_SIGNING(mavlink::dialects::common::SETUP_SIGNING_DATA {
            initial_timestamp: 1,
            target_system: 1,
            target_component: 1,
            secret_key: [0x42; 32],
        });
        let mut setup_frame = Vec::new();
        mavlink::write_v2_msg(&mut setup_frame, mavlink::MavHeader::default(), &setup).unwrap();
        // WHEN both are logged
        let mut w = TlogWriter::new(Vec::new());
        w.write_frame(1, &buf[..n]).unwrap();
        w.write_frame(2, &setup_frame).unwrap();
        let log = w.into_inner().unwrap();
        // THEN the log holds the HEARTBEAT unsigned, and no key bytes
        let recs: Vec<_> = records(&log).collect();
        assert_eq!(recs.len(), 1);
        assert_eq!(recs[0].frame, &a[..]);
        assert!(!log.windows(8).any(|w| w == [0x42; 8]));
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
    fn test_records_stop_at_a_corrupt_frame() {
        let a = heartbeat_frame(1);
        let mut bad = heartbeat_frame(2);
        let last = bad.len() - 1;
        bad[last] ^= 0xFF;
        let mut w = TlogWriter::new(Vec::new());
        w.write_frame(5, &a).unwrap();
        w.write_frame(6, &bad).unwrap();
        w.write_frame(7, &a).unwrap();
        let bytes = w.into_inner().unwrap();
        let recs: Vec<_> = records(&bytes).collect();
        assert_eq!(recs.len(), 1);
        assert_eq!(recs[0].frame, &a[..]);
        assert_eq!(records(&[]).count(), 0);
        assert_eq!(records(&[0u8; 8]).count(), 0);
    }

    #[test]
    fn test_frames_are_slices_of_the_datagram() {
        let a = heartbeat_frame(3);
        let b = heartbeat_frame(4);
        let mut datagram = vec![0x42, 0x42];
        datagram.extend_from_slice(&a);
        // A stray start byte whose length runs past the end hides nothing behind it: the walk
        // resynchronises as the firmware's does.
        datagram.extend_from_slice(&[0xFD, 0xFF, 0x00]);
        datagram.extend_from_slice(&b);
        let got: Vec<&[u8]> = frames(&datagram).collect();
        assert_eq!(got, vec![&a[..], &b[..]]);
        assert_eq!(valid_frames(&datagram), vec![a, b]);
    }
}
