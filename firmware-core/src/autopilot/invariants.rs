//! The autopilot's invariants, checked from outside after every datagram and step, and the
//! ground-station helpers they need. One copy for the random-input test (`tests.rs`) and the fuzz
//! target (`fuzz/fuzz_targets/autopilot.rs`). Host builds only (`std`).
//!
//! [`Watch::check`]: every parameter in its range, the actuator commands and the setpoint finite
//! and within limits, the medium moving along Figure 5, the task fitting the mode and arming,
//! a step's HEARTBEAT telling the mode and armed state as they are, each stored plan (mission,
//! geofence, rally points) changing only with an accepted transfer or clear of that plan, FTP
//! answered with a well-formed ACK or NAK, and while signing is on every frame sent signed and
//! the key in none. [`download`] / [`download_plan`]: a plan as a ground station reads it back,
//! to compare with [`Watch::accepted`] / [`Watch::accepted_plan`].

use super::flight_mode::FlightMode;
use super::navigator::Task;
use super::{Autopilot, COMPONENT_ID};
use crate::feedback::Actuators;
use crate::flight::MediumMode;
use crate::link::ftp::DATA_LEN as FTP_DATA_LEN;
use crate::link::wire::{self, gcs};

use crate::mission::{MissionItem, PlanKind};
use crate::params::Param;
use mavlink::dialects::common::*;
use std::vec::Vec;

/// A ground station: encodes messages as datagrams with its own sequence numbers.
pub struct Gcs {
    /// Sequence number of the next frame.
    pub seq: u8,
}

impl Default for Gcs {
    fn default() -> Self {
        Self::new()
    }
}

impl Gcs {
    /// A ground station whose first frame has sequence number 0.
    pub fn new() -> Self {
        Self { seq: 0 }
    }

    /// `msg` as a datagram (one MAVLink 2 frame).
    pub fn datagram(&mut self, msg: &MavMessage) -> Vec<u8> {
        let frame = gcs::frame(self.seq, msg);
        self.seq = self.seq.wrapping_add(1);
        Vec::from(frame.raw_bytes())
    }

    /// Send `msg` to `ap` at `now_us` from peer 0.
    pub fn send(&mut self, ap: &mut Autopilot, now_us: u64, msg: &MavMessage) {
        let d = self.datagram(msg);
        ap.handle_datagram(now_us, 0, &d);
    }

    /// COMMAND_LONG `cmd` to the autopilot now; the frames it answers with.
    pub fn command(&mut self, ap: &mut Autopilot, cmd: MavCmd, p: [f32; 7]) -> Vec<MavMessage> {
        let now = ap.vehicle.now_us;
        self.send(
            ap,
            now,
            &gcs::command_long(cmd, p, ap.boot.system_id, COMPONENT_ID),
        );
        drain(ap)
    }

    /// A ground station HEARTBEAT at `now_us`.
    pub fn heartbeat(&mut self, ap: &mut Autopilot, now_us: u64) {
        self.send(ap, now_us, &gcs::heartbeat());
    }
}

/// Every frame the autopilot has queued, decoded (panics on a frame that does not check out,
/// and while signing is on on a frame that is not signed or holds the key).
pub fn drain(ap: &mut Autopilot) -> Vec<MavMessage> {
    let mut out = Vec::new();
    let mut buf = [0u8; 280];
    // The key, when it is one that cannot turn up in a frame by chance (8+ distinct bytes).
    let key = ap.signing_record().map(|r| {
        let mut k = [0u8; 32];
        k.copy_from_slice(&r[4..36]);
        k
    });
    let distinct_key = key.filter(|k| {
        let mut seen = [false; 256];
        k.iter().for_each(|&b| seen[b as usize] = true);
        seen.iter().filter(|&&x| x).count() >= 8
    });
    while let Some(n) = ap.poll_transmit(&mut buf) {
        if let Some(k) = distinct_key {
            assert!(
                !buf[..n].windows(k.len()).any(|w| w == k),
                "the signing key went out in a frame"
            );
        }
        for f in wire::Frames::new(&buf[..n]) {
            let f = f.expect("autopilot frames are well formed");
            assert_eq!((f.sysid, f.compid), (ap.boot.system_id, COMPONENT_ID));
            assert_eq!(
                f.signature().is_some(),
                key.is_some(),
                "frame {} signed while signing is {}",
                f.msgid,
                if key.is_some() { "on" } else { "off" }
            );
            match f.parse() {
                Ok(m) => out.push(m),
                // The acknowledgement of a command id or mission type the dialect lacks (raw
                // COMMAND_ACK / MISSION_ACK frames).
                Err(_) if f.msgid == 77 || f.msgid == 47 => {}
                Err(e) => panic!("autopilot frame {} does not parse: {e:?}", f.msgid),
            }
        }
    }
    out
}

/// A mission item as bits (NaN parameters compare equal to themselves).
pub fn item_bits(m: &MissionItem) -> [u32; 10] {
    [
        m.command as u32,
        m.frame as u32,
        m.param1.to_bits(),
        m.param2.to_bits(),
        m.param3.to_bits(),
        m.param4.to_bits(),
        m.x as u32,
        m.y as u32,
        m.z.to_bits(),
        m.autocontinue as u32,
    ]
}

/// The plans in [`Watch`]'s order.
pub const PLANS: [PlanKind; 3] = [PlanKind::Mission, PlanKind::Fence, PlanKind::Rally];

/// The stored mission as uploaded.
pub fn stored_bits(ap: &Autopilot) -> Vec<[u32; 10]> {
    stored_plan_bits(ap, PlanKind::Mission)
}

/// The stored plan `kind` as uploaded.
pub fn stored_plan_bits(ap: &Autopilot, kind: PlanKind) -> Vec<[u32; 10]> {
    let service = ap.mission();
    let items = match kind {
        PlanKind::Mission => service.store().items(),
        PlanKind::Fence => service.fence().items(),
        PlanKind::Rally => service.rally().items(),
    };
    items.iter().map(|i| item_bits(&i.uploaded)).collect()
}

/// The mission as a ground station downloads it (MISSION_REQUEST_LIST, MISSION_REQUEST_INT for
/// each item, MISSION_ACK).
pub fn download(ap: &mut Autopilot, gcs: &mut Gcs) -> Vec<[u32; 10]> {
    download_plan(ap, gcs, PlanKind::Mission)
}

/// The plan `kind` as a ground station downloads it (as [`download`], of its mission type).
pub fn download_plan(ap: &mut Autopilot, gcs: &mut Gcs, kind: PlanKind) -> Vec<[u32; 10]> {
    let now = ap.vehicle.now_us;
    let (target_system, target_component) = (ap.boot.system_id, COMPONENT_ID);
    let mission_type = kind.mission_type();
    gcs.send(
        ap,
        now,
        &MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system,
            target_component,
            mission_type,
        }),
    );
    let count = drain(ap)
        .iter()
        .find_map(|m| match m {
            MavMessage::MISSION_COUNT(c) => Some(c.count),
            _ => None,
        })
        .expect("MISSION_COUNT");
    let mut items = Vec::new();
    for seq in 0..count {
        gcs.send(
            ap,
            now,
            &MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system,
                target_component,
                mission_type,
            }),
        );
        let item = drain(ap)
            .iter()
            .find_map(|m| match m {
                MavMessage::MISSION_ITEM_INT(i)
                    if i.seq == seq && i.mission_type == mission_type =>
                {
                    Some(crate::link::mission_item::from_item_int(i))
                }
                _ => None,
            })
            .unwrap_or_else(|| panic!("item {seq} of {count}"));
        items.push(item_bits(&item));
    }
    gcs.send(
        ap,
        now,
        &MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system,
            target_component,
            mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
            mission_type,
            opaque_id: 0,
        }),
    );
    drain(ap);
    items
}

/// FTP reply opcodes (MAVLink FTP).
const FTP_ACK: u8 = 128;
const FTP_NAK: u8 = 129;

/// One step of the medium machine (Figure 5) that may be seen between two observations:
/// into a critical mode only from the one before it, into SURFACE only from a critical mode.
fn medium_step_legal(from: MediumMode, to: MediumMode) -> bool {
    use MediumMode as M;
    from == to
        || match to {
            M::EntryDecel => from == M::Air,
            M::EntryFlip => from == M::EntryDecel,
            M::EntryDive => from == M::EntryFlip,
            M::ExitFlip => from == M::Water,
            M::ExitAccel => from == M::ExitFlip,
            M::Surface => from.is_critical(),
            M::Air | M::Water => true,
        }
}

/// What the checker knows between two observations.
pub struct Watch {
    pub medium: MediumMode,
    /// The mission last accepted (MISSION_ACK ACCEPTED), as uploaded.
    pub accepted: Vec<[u32; 10]>,
    /// The geofence and the rally points last accepted, as uploaded.
    pub accepted_fence: Vec<[u32; 10]>,
    pub accepted_rally: Vec<[u32; 10]>,
}

impl Watch {
    /// Watch `ap` from its state now.
    pub fn new(ap: &Autopilot) -> Self {
        Self {
            medium: ap.status().medium,
            accepted: stored_plan_bits(ap, PlanKind::Mission),
            accepted_fence: stored_plan_bits(ap, PlanKind::Fence),
            accepted_rally: stored_plan_bits(ap, PlanKind::Rally),
        }
    }

    /// The plan `kind` last accepted.
    pub fn accepted_plan(&mut self, kind: PlanKind) -> &mut Vec<[u32; 10]> {
        match kind {
            PlanKind::Mission => &mut self.accepted,
            PlanKind::Fence => &mut self.accepted_fence,
            PlanKind::Rally => &mut self.accepted_rally,
        }
    }

    /// The autopilot's invariants after a datagram or a step (`out`: the frames it sent,
    /// `act`: a step's actuator commands).
    #[track_caller]
    pub fn check(&mut self, ap: &Autopilot, out: &[MavMessage], act: Option<&Actuators>, at: &str) {
        // Every parameter in its range.
        for p in Param::ALL {
            let v = ap.params().get(p);
            assert!(p.def().accepts(v), "{at}: {p} = {v}");
        }
        // Outputs finite and within their limits.
        if let Some(a) = act {
            let omega_max = ap.params().get(Param::MOT_OMEGA_MAX);
            for w in a.rotor_omega_cmd_rad_s {
                assert!((0.0..=omega_max).contains(&w), "{at}: rotor {w}");
            }
            let arm = a.arm_angle_cmd_rad;
            assert!(
                (-1e-3..=core::f32::consts::PI + 1e-3).contains(&arm),
                "{at}: arm {arm}"
            );
        }
        // The controller's state finite (a NaN there would stay for good).
        let effort = ap.fc.last_effort();
        assert!(
            effort.iter().all(|u| u.is_finite()),
            "{at}: effort {effort:?}"
        );
        let s = ap.status();
        if let Some(sp) = s.setpoint {
            let finite = sp
                .position_enu_m
                .iter()
                .chain(sp.velocity_enu_m_s.iter())
                .all(|v| v.is_finite())
                && sp.yaw_rad.is_finite();
            assert!(finite, "{at}: {sp:?}");
        }
        // The medium moves along the Figure 5 machine.
        assert!(
            medium_step_legal(self.medium, s.medium),
            "{at}: {:?} -> {:?}",
            self.medium,
            s.medium
        );
        self.medium = s.medium;
        // Motors only armed; disarmed, no task; armed, a task that fits the mode.
        assert!(!s.motors_on || s.armed, "{at}: motors on disarmed");
        let task = ap.guidance.task();
        let fits = match (s.armed, s.mode) {
            (false, _) => task == Task::Idle,
            (true, FlightMode::Takeoff) => matches!(task, Task::Takeoff { .. }),
            (true, FlightMode::Land) => matches!(task, Task::Land { .. }),
            (true, FlightMode::Rtl) => matches!(task, Task::Rtl { .. }),
            (true, FlightMode::Hold) => matches!(task, Task::Goto { .. } | Task::Idle),
            (true, FlightMode::Offboard) => {
                matches!(
                    task,
                    Task::Goto { .. } | Task::Velocity { .. } | Task::Track { .. } | Task::Idle
                )
            }
            (true, FlightMode::Mission) => true,
        };
        assert!(fits, "{at}: {} armed {} with {task:?}", s.mode, s.armed);
        // A step's HEARTBEAT says the mode and armed state as they are (a step sends it last).
        // Not a datagram's: one of several frames may ask for a HEARTBEAT and a later one change
        // the mode, whose HEARTBEAT then goes with the next step.
        let step_heartbeat = out.iter().rev().find_map(|m| match m {
            MavMessage::HEARTBEAT(h) if act.is_some() => Some(h),
            _ => None,
        });
        if let Some(hb) = step_heartbeat {
            assert_eq!(
                FlightMode::from_custom_mode(hb.custom_mode),
                Some(s.mode),
                "{at}"
            );
            let armed = hb
                .base_mode
                .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
            assert_eq!(armed, s.armed, "{at}");
        }
        // Each stored plan changes only with an accepted transfer or clear of that plan (or
        // of all plans).
        for kind in PLANS {
            let stored = stored_plan_bits(ap, kind);
            if stored != *self.accepted_plan(kind) {
                let acked = out.iter().any(|m| {
                    matches!(m, MavMessage::MISSION_ACK(a)
                        if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED
                            && (a.mission_type == kind.mission_type()
                                || a.mission_type == MavMissionType::MAV_MISSION_TYPE_ALL))
                });
                assert!(
                    acked,
                    "{at}: {} changed without MISSION_ACK ACCEPTED",
                    kind.name()
                );
                *self.accepted_plan(kind) = stored;
            }
        }
        // FTP is answered with an ACK, or a NAK with its error code, the data within the
        // payload (the request's opcode is echoed, whatever it was).
        for m in out {
            if let MavMessage::FILE_TRANSFER_PROTOCOL(f) = m {
                let (opcode, size) = (f.payload[3], f.payload[4] as usize);
                assert!(
                    opcode == FTP_ACK || opcode == FTP_NAK,
                    "{at}: FTP reply opcode {opcode}"
                );
                assert!(size <= FTP_DATA_LEN, "{at}: FTP reply size {size}");
                assert!(
                    opcode == FTP_ACK || (size >= 1 && f.payload[12] != 0),
                    "{at}: FTP NAK without an error code"
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::BootConfig;

    /// Found by the autopilot fuzz target (a checker false positive): a NAK echoes the request's
    /// opcode, here an unknown 255, which the checker first took for a malformed reply.
    /// `fuzz/corpus/autopilot/regress-ftp-unknown-opcode-nak`.
    #[test]
    fn test_ftp_unknown_opcode_nak_keeps_the_invariants() {
        let mut ap = Autopilot::new(BootConfig::new(1, 38.867, 121.531, 0.0));
        let mut watch = Watch::new(&ap);
        let mut gcs = Gcs::new();
        let mut payload = [0u8; 251];
        payload[3] = 255;
        let msg = MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: COMPONENT_ID,
            payload,
        });
        gcs.send(&mut ap, 0, &msg);
        let out = drain(&mut ap);
        let nak = out.iter().find_map(|m| match m {
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => Some(f.payload),
            _ => None,
        });
        let nak = nak.expect("an FTP reply");
        assert_eq!((nak[3], nak[5]), (FTP_NAK, 255));
        watch.check(&ap, &out, None, "ftp");
    }
}
