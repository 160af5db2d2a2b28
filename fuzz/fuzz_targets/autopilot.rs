//! The whole onboard receive path: an [`Autopilot`] fed any sequence of datagrams from three
//! peers, with time stepping and the vehicle moved between air, water, the surface layer and
//! tilted over. After every datagram and every step the invariants of
//! `firmware_core::autopilot::invariants::Watch::check` hold (no panic, parameters in range,
//! finite setpoint, effort and actuator commands within limits, the medium along Figure 5, the
//! mode machine and its task in a legal state, HEARTBEAT truthful, each plan (mission, geofence,
//! rally) changed only by an accepted transfer, FTP answered well-formed, every frame signed
//! while signing is on); on request a ground station downloads the three plans, which must be
//! the ones last accepted.
//!
//! Input: byte 0 picks the start (disarmed on the surface, armed hovering, armed under water);
//! then records, each a tag byte and its data:
//! - `tag % 4 == 0`: a datagram from peer `(tag >> 2) % 3`, u16 LE length, then that many bytes;
//!   with bit 7 of the tag set, the bytes are a message the harness frames (first byte: which
//!   of [`FRAMED_IDS`], the rest the payload) with a good CRC, signed with the vehicle's key
//!   while signing is on, so that mutated payloads and a signed link get past the frame checks;
//! - `tag % 4 == 1`: `1 + (tag >> 2) % 16` control steps of 10 ms;
//! - `tag % 4 == 2`: the vehicle moves: preset `(tag >> 2) % 8` (the last takes three bytes of
//!   position, 0.25 m each);
//! - `tag % 4 == 3`: `(tag >> 2) % 4`: 0: quiet for 15 s then download and compare; 1: a time
//!   jump of 2^((tag >> 4) % 16) ms in one step; 2, 3: one step.
//!
//! `fuzz/seeds.py` writes seeds in this format from tlogs and the known bug classes.
#![no_main]

use firmware_core::autopilot::invariants::{download_plan, drain, Gcs, Watch, PLANS};
use firmware_core::autopilot::{Autopilot, BootConfig, ARM_FORCE_MAGIC};
use firmware_core::feedback::Feedback;
use firmware_core::link::log_protocol::{LogInfo, LogWant};
use firmware_core::link::signing::{timestamp_of_unix_us, Signing};
use firmware_core::link::wire;
use firmware_core::sensors::Sensors;
use libfuzzer_sys::fuzz_target;
use mavlink::dialects::common::{MavCmd, MavMessage};
use mavlink::{MavHeader, Message};

const STEP_US: u64 = 10_000;
/// Longer than every transfer's timeout (5 s at speed-up 1).
const QUIET_US: u64 = 15_000_000;
const QUIET_STEP_US: u64 = 1_000_000;
/// Largest datagram taken from one record (a UDP datagram the host reads is at most this).
const MAX_DATAGRAM: usize = 2048;
const UNIX_AT_BOOT_US: u64 = 1_700_000_000_000_000;
/// Messages a framed record can carry: what the receive path, the mission and parameter
/// services and FTP handle, and RADIO_STATUS (allowed unsigned).
const FRAMED_IDS: [u32; 33] = [
    0, 4, 11, 20, 21, 22, 23, 37, 38, 39, 40, 41, 43, 44, 45, 47, 51, 66, 69, 73, 75, 76, 84, 86,
    109, 110, 111, 256, 117, 119, 121, 122, 82,
];

/// The logs the host side of the log-download protocol serves here: two, one of 1000 bytes and
/// one empty (the host's `sim::log_files` reads files; this is the same answer from memory).
const LOG_BYTES: usize = 1000;
const LOGS: [LogInfo; 2] = [
    LogInfo {
        size_bytes: LOG_BYTES as u32,
        time_utc_s: 1_700_000_000,
    },
    LogInfo {
        size_bytes: 0,
        time_utc_s: 1_700_000_001,
    },
];

/// What the SITL's runner does around a step: the GNSS fix follows an injected GPS failure
/// (SIM_GPS_OFF), and what the log-download protocol wants is answered.
fn host_side(ap: &mut Autopilot) {
    ap.sense(&Sensors {
        gps_fix: !ap.sim_settings().gps_off,
        ..Sensors::at_rest()
    });
    static LOG0: [u8; LOG_BYTES] = {
        let mut b = [0u8; LOG_BYTES];
        let mut i = 0;
        while i < LOG_BYTES {
            b[i] = i as u8;
            i += 1;
        }
        b
    };
    match ap.log_want() {
        Some(LogWant::List) => ap.log_list(&LOGS),
        Some(LogWant::Data { id, ofs, len }) => {
            let log: Option<&[u8]> = match id {
                0 => Some(&LOG0),
                1 => Some(&[]),
                _ => None,
            };
            let bytes = log.map(|l| {
                let from = (ofs as usize).min(l.len());
                &l[from..(from + len as usize).min(l.len())]
            });
            ap.log_data(id, ofs, bytes);
        }
        None => {}
    }
}

fn fb_at(p: [f32; 3], arm_angle_rad: f32) -> Feedback {
    Feedback {
        position_enu_m: p,
        arm_angle_rad,
        ..Feedback::at_rest()
    }
}

/// Where the vehicle is: hovering, higher and away, deep (arms flipped), floating, in the
/// layer, tilted over, just under the surface, or anywhere nearby.
fn preset(k: u8, xyz: [u8; 3]) -> Feedback {
    use core::f32::consts::PI;
    match k % 8 {
        0 => fb_at([0.0, 0.0, 2.5], 0.0),
        1 => fb_at([2.0, 1.0, 5.0], 0.0),
        2 => fb_at([3.0, 4.0, -3.0], PI),
        3 => fb_at([0.0, 0.0, -0.05], 0.0),
        4 => fb_at([0.0, 0.0, 0.2], 0.0),
        5 => Feedback {
            euler_rad: [1.4, 0.0, 0.0],
            ..fb_at([0.0, 0.0, 2.5], 0.0)
        },
        6 => fb_at([0.0, 0.0, -0.3], PI),
        _ => {
            let p = xyz.map(|b| b as i8 as f32 * 0.25);
            fb_at(p, if p[2] < 0.0 { PI } else { 0.0 })
        }
    }
}

/// The autopilot under test, its clock and feedback, the checker.
struct Run {
    ap: Autopilot,
    gcs: Gcs,
    now_us: u64,
    fb: Feedback,
    watch: Watch,
    /// The ground station's signer, keyed as the vehicle is.
    signer: Signing,
}

impl Run {
    fn new(start: u8) -> Self {
        let boot = BootConfig {
            unix_time_at_boot_us: UNIX_AT_BOOT_US,
            ..BootConfig::new(1, 38.867, 121.531, 0.0)
        };
        let ap = Autopilot::new(boot);
        let fb = match start % 3 {
            0 => preset(3, [0; 3]),
            1 => preset(0, [0; 3]),
            _ => preset(2, [0; 3]),
        };
        let watch = Watch::new(&ap);
        let mut run = Run {
            ap,
            gcs: Gcs::new(),
            now_us: 0,
            fb,
            watch,
            signer: Signing::default(),
        };
        run.steps(20, STEP_US);
        if start % 3 != 0 {
            let arm = [1.0, ARM_FORCE_MAGIC, 0.0, 0.0, 0.0, 0.0, 0.0];
            let out = run
                .gcs
                .command(&mut run.ap, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, arm);
            run.watch.check(&run.ap, &out, None, "arm");
            run.steps(20, STEP_US);
        }
        run
    }

    fn steps(&mut self, n: u32, dt_us: u64) {
        for _ in 0..n {
            self.now_us = self.now_us.saturating_add(dt_us);
            let act = self.ap.step(self.now_us, &self.fb);
            host_side(&mut self.ap);
            let out = drain(&mut self.ap);
            self.watch.check(&self.ap, &out, Some(&act), "step");
        }
    }

    fn datagram(&mut self, peer: u8, bytes: &[u8]) {
        self.ap.handle_datagram(self.now_us, peer, bytes);
        let out = drain(&mut self.ap);
        self.watch.check(&self.ap, &out, None, "datagram");
    }

    /// `bytes` as one MAVLink 2 frame from the ground station (see the input format), signed
    /// while the vehicle signs.
    fn framed(&mut self, peer: u8, bytes: &[u8]) {
        let Some((&which, payload)) = bytes.split_first() else {
            return;
        };
        let msgid = FRAMED_IDS[which as usize % FRAMED_IDS.len()];
        let header = MavHeader {
            system_id: wire::gcs::SYSTEM_ID.into(),
            component_id: wire::gcs::COMPONENT_ID,
            sequence: self.gcs.seq,
        };
        self.gcs.seq = self.gcs.seq.wrapping_add(1);
        let raw = wire::encode_raw(header, msgid, payload, MavMessage::extra_crc(msgid));
        let mut buf = [0u8; 300];
        let mut n = raw.raw_bytes().len();
        buf[..n].copy_from_slice(raw.raw_bytes());
        if let Some(record) = self.ap.signing_record() {
            let mut key = [0u8; 32];
            key.copy_from_slice(&record[4..36]);
            self.signer.set_key(&key, 0);
            let clock = timestamp_of_unix_us(UNIX_AT_BOOT_US.saturating_add(self.now_us));
            n = self.signer.sign(&mut buf, n, peer, clock);
        }
        self.datagram(peer, &buf[..n]);
    }

    fn download_matches(&mut self) {
        self.steps((QUIET_US / QUIET_STEP_US) as u32, QUIET_STEP_US);
        if self.ap.signing_on() {
            // The ground station's download is unsigned: dropped, nothing to compare.
            return;
        }
        for kind in PLANS {
            let got = download_plan(&mut self.ap, &mut self.gcs, kind);
            assert_eq!(
                got,
                *self.watch.accepted_plan(kind),
                "downloaded {}",
                kind.name()
            );
            let out: Vec<MavMessage> = drain(&mut self.ap);
            self.watch.check(&self.ap, &out, None, "download");
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&start, mut rest)) = data.split_first() else {
        return;
    };
    let mut run = Run::new(start);
    while let Some((&tag, tail)) = rest.split_first() {
        rest = tail;
        match tag % 4 {
            0 => {
                let len = match rest {
                    [a, b, ..] => u16::from_le_bytes([*a, *b]) as usize,
                    _ => rest.len(),
                };
                rest = rest.get(2..).unwrap_or(&[]);
                let n = len.min(rest.len()).min(MAX_DATAGRAM);
                let (dgram, tail) = rest.split_at(n);
                rest = tail;
                if tag & 0x80 != 0 {
                    run.framed((tag >> 2) % 3, dgram);
                } else {
                    run.datagram((tag >> 2) % 3, dgram);
                }
            }
            1 => run.steps(1 + ((tag >> 2) % 16) as u32, STEP_US),
            2 => {
                let mut xyz = [0u8; 3];
                if (tag >> 2) % 8 == 7 {
                    for b in xyz.iter_mut() {
                        if let Some((&x, tail)) = rest.split_first() {
                            *b = x;
                            rest = tail;
                        }
                    }
                }
                run.fb = preset(tag >> 2, xyz);
            }
            _ => match (tag >> 2) % 4 {
                0 => run.download_matches(),
                1 => run.steps(1, 1000 << ((tag >> 4) % 16)),
                _ => run.steps(1, STEP_US),
            },
        }
    }
});
