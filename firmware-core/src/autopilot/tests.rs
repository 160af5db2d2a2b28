//! Host tests of the aggregate: an autopilot built in a state (`disarmed_on_surface()`,
//! `armed_hover()`, ...), datagrams from a ground station made with the mavlink crate, frames
//! out decoded (and one golden frame). Named test_<state>_<event>.

use super::invariants::{download, drain, stored_bits, Gcs, Watch};
use super::*;
use crate::link::param_protocol;
use crate::link::streams::STREAMS;
use crate::link::telemetry;
use crate::link::wire::{self, gcs};
use crate::mission::PlanKind;
use crate::params::Param;
use mavlink::dialects::common::*;
use mavlink::{MavHeader, Message};
use std::vec::Vec;

/// Geofence, rally points, guided go-tos and mission safety (issues 10 and 11).
mod plans;

const GCS_SYS: u8 = gcs::SYSTEM_ID;
const STEP_US: u64 = 10_000;

fn boot() -> BootConfig {
    BootConfig {
        unix_time_at_boot_us: 1_700_000_000_000_000,
        ..BootConfig::new(1, 38.867, 121.531, 0.0)
    }
}

fn fb_at(p: [f32; 3], arm_angle_rad: f32) -> Feedback {
    Feedback {
        position_enu_m: p,
        arm_angle_rad,
        ..Feedback::at_rest()
    }
}

const NAN7: [f32; 7] = [f32::NAN; 7];

fn p7(first: &[f32]) -> [f32; 7] {
    let mut p = NAN7;
    p[..first.len()].copy_from_slice(first);
    p
}

/// Step for `seconds` with constant feedback; returns every frame sent.
fn run(ap: &mut Autopilot, fb: &Feedback, seconds: f32) -> Vec<MavMessage> {
    let mut out = Vec::new();
    let n = (seconds * 1e6 / STEP_US as f32) as u64;
    for _ in 0..n {
        let t = ap.vehicle.now_us + STEP_US;
        ap.step(t, fb);
        out.extend(drain(ap));
    }
    out
}

fn acks(msgs: &[MavMessage]) -> Vec<(MavCmd, MavResult)> {
    msgs.iter()
        .filter_map(|m| match m {
            MavMessage::COMMAND_ACK(a) => Some((a.command, a.result)),
            _ => None,
        })
        .collect()
}

/// The STATUSTEXTs, chunks joined.
fn texts(msgs: &[MavMessage]) -> Vec<std::string::String> {
    crate::link::outbox::join_texts(msgs)
}

/// Asserts that some STATUSTEXT in `msgs` is `what` it should be (all texts shown if none is).
#[track_caller]
fn assert_said(msgs: &[MavMessage], what: impl Fn(&str) -> bool) {
    let all = texts(msgs);
    assert!(all.iter().any(|t| what(t)), "{all:?}");
}

fn last_heartbeat(msgs: &[MavMessage]) -> HEARTBEAT_DATA {
    msgs.iter()
        .rev()
        .find_map(|m| match m {
            MavMessage::HEARTBEAT(h) => Some(h.clone()),
            _ => None,
        })
        .expect("a heartbeat")
}

const FLOAT: [f32; 3] = [0.0, 0.0, -0.05];

fn disarmed_on_surface() -> Autopilot {
    let mut ap = Autopilot::new(boot());
    run(&mut ap, &fb_at(FLOAT, 0.0), 0.5);
    ap
}

fn armed_on_surface() -> Autopilot {
    let mut ap = disarmed_on_surface();
    let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p7(&[1.0]));
    assert_eq!(
        acks(&out),
        [(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            MavResult::MAV_RESULT_ACCEPTED
        )]
    );
    ap
}

const HOVER: [f32; 3] = [0.0, 0.0, 2.5];

/// Armed, in Hold, hovering 2.5 m above the surface (the feedback says so; no plant here).
fn armed_hover() -> Autopilot {
    let mut ap = Autopilot::new(boot());
    run(&mut ap, &fb_at(HOVER, 0.0), 0.2);
    let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p7(&[1.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    run(&mut ap, &fb_at(HOVER, 0.0), 0.2);
    assert!(ap.status().motors_on);
    ap
}

const DEEP: [f32; 3] = [3.0, 4.0, -3.0];

/// Armed, in Hold, 3 m under water with the arms flipped.
fn armed_underwater() -> Autopilot {
    let mut ap = Autopilot::new(boot());
    let fb = fb_at(DEEP, core::f32::consts::PI);
    run(&mut ap, &fb, 0.2);
    let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p7(&[1.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    run(&mut ap, &fb, 0.2);
    assert_eq!(ap.status().medium, MediumMode::Water);
    ap
}

fn setpoint(ap: &Autopilot) -> Setpoint {
    ap.status().setpoint.expect("a setpoint")
}

// ---------------------------------------------------------------- identity and streams

#[test]
fn test_boot_first_frame_is_golden_heartbeat() {
    let mut ap = Autopilot::new(boot());
    ap.step(0, &fb_at(FLOAT, 0.0));
    let mut buf = [0u8; 280];
    let n = ap.poll_transmit(&mut buf).unwrap();
    // HEARTBEAT seq 0 from 1/1: custom_mode HOLD (4<<16 | 3<<24), QUADROTOR, PX4 (12),
    // base_mode CUSTOM|STABILIZE|GUIDED|AUTO, STANDBY, MAVLink 3; CRC computed independently.
    let golden = [
        0xFD, 0x09, 0x00, 0x00, 0x00, 0x01, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x04, 0x03, 0x02,
        0x0C, 0x1D, 0x03, 0x03, 0x2D, 0xC7,
    ];
    assert_eq!(&buf[..n], &golden);
}

#[test]
fn test_disarmed_on_surface_heartbeat_at_1hz_and_default_streams() {
    let mut ap = disarmed_on_surface();
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 5.0);
    let hb: Vec<_> = out
        .iter()
        .filter_map(|m| match m {
            MavMessage::HEARTBEAT(h) => Some(h.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(hb.len(), 5);
    let h = &hb[0];
    assert_eq!(h.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);
    assert_eq!(h.mavtype, telemetry::MAV_TYPE);
    assert!(h
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED));
    assert!(!h
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
    assert_eq!(h.custom_mode, FlightMode::Hold.custom_mode());
    for def in STREAMS.iter().filter(|d| d.default_interval_us > 0) {
        let n = out.iter().filter(|m| m.message_id() == def.msg_id).count() as u64;
        let expect = 5_000_000 / def.default_interval_us as u64;
        assert!(
            n + 1 >= expect && n <= expect + 1,
            "message {}: {n} of {expect}",
            def.msg_id
        );
    }
    let landed = out.iter().find_map(|m| match m {
        MavMessage::EXTENDED_SYS_STATE(e) => Some(e.landed_state),
        _ => None,
    });
    assert_eq!(landed, Some(MavLandedState::MAV_LANDED_STATE_ON_GROUND));
}

#[test]
fn test_disarmed_on_surface_sys_status_armable_and_gps() {
    let mut ap = disarmed_on_surface();
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 1.0);
    let s = out
        .iter()
        .find_map(|m| match m {
            MavMessage::SYS_STATUS(s) => Some(s.clone()),
            _ => None,
        })
        .unwrap();
    for bit in [
        MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS,
        MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK,
    ] {
        assert!(s.onboard_control_sensors_present.contains(bit));
        assert!(s.onboard_control_sensors_health.contains(bit));
    }
    // Tilted 45 degrees: not armable, PREARM_CHECK health cleared.
    let mut tilted = fb_at(FLOAT, 0.0);
    tilted.euler_rad = [0.8, 0.0, 0.0];
    let out = run(&mut ap, &tilted, 1.0);
    let s = out
        .iter()
        .find_map(|m| match m {
            MavMessage::SYS_STATUS(s) => Some(s.clone()),
            _ => None,
        })
        .unwrap();
    assert!(!s
        .onboard_control_sensors_health
        .contains(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK));
}

#[test]
fn test_underwater_telemetry_reads_depth() {
    let mut ap = armed_underwater();
    let out = run(&mut ap, &fb_at(DEEP, core::f32::consts::PI), 1.0);
    let g = out
        .iter()
        .find_map(|m| match m {
            MavMessage::GLOBAL_POSITION_INT(g) => Some(g.clone()),
            _ => None,
        })
        .unwrap();
    assert_eq!(g.relative_alt, -3000);
    assert_eq!(g.alt, -3000);
    let p = out
        .iter()
        .find_map(|m| match m {
            MavMessage::SCALED_PRESSURE(p) => Some(p.press_abs),
            _ => None,
        })
        .unwrap();
    assert!(
        (p - (1013.25 + 1000.0 * 9.80665 * 3.0 / 100.0)).abs() < 0.01,
        "{p}"
    );
    let esc = out.iter().any(|m| matches!(m, MavMessage::ESC_STATUS(_)));
    let servo = out.iter().find_map(|m| match m {
        MavMessage::SERVO_OUTPUT_RAW(s) => Some(s.servo5_raw),
        _ => None,
    });
    assert!(esc);
    assert_eq!(servo, Some(2000), "arms in the water configuration");
}

// ---------------------------------------------------------------- arming

#[test]
fn test_disarmed_on_surface_arm_accepted_motors_idle() {
    let mut ap = armed_on_surface();
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 1.1);
    let h = last_heartbeat(&out);
    assert!(h
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
    assert_eq!(h.system_status, MavState::MAV_STATE_ACTIVE);
    assert!(
        !ap.status().motors_on,
        "armed in Hold on the surface: waiting, motors off"
    );
    assert!(texts(&out).is_empty() || !texts(&out).iter().any(|t| t.contains("denied")));
}

#[test]
fn test_disarmed_tilted_arm_denied_then_forced() {
    let mut ap = disarmed_on_surface();
    let mut tilted = fb_at(FLOAT, 0.0);
    tilted.euler_rad = [0.0, 0.9, 0.0];
    run(&mut ap, &tilted, 0.1);
    let mut gcs = Gcs::new();
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p7(&[1.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
    assert_said(&out, |t| t.starts_with("Arming denied: tilt"));
    assert!(!ap.is_armed());
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        p7(&[1.0, 21196.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert!(ap.is_armed());
}

#[test]
fn test_disarmed_arm_bad_param1_denied() {
    let mut ap = disarmed_on_surface();
    for p1 in [f32::NAN, 2.0, -1.0] {
        let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p7(&[p1]));
        assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED, "{p1}");
        assert!(!texts(&out).is_empty());
    }
}

#[test]
fn test_armed_hover_disarm_denied_unless_forced() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p7(&[0.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
    assert!(ap.is_armed());
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        p7(&[0.0, 21196.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert!(!ap.is_armed());
}

// ---------------------------------------------------------------- modes and commands

#[test]
fn test_disarmed_do_set_mode_px4_encoding() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    for mode in [
        FlightMode::Rtl,
        FlightMode::Land,
        FlightMode::Takeoff,
        FlightMode::Offboard,
        FlightMode::Hold,
    ] {
        let (main, sub) = mode.px4_main_sub();
        let out = gcs.command(
            &mut ap,
            MavCmd::MAV_CMD_DO_SET_MODE,
            p7(&[1.0, main as f32, sub as f32]),
        );
        assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED, "{mode}");
        assert_said(&out, |t| t.starts_with(&std::format!("Mode {mode}")));
        let out = run(&mut ap, &fb_at(FLOAT, 0.0), 1.0);
        assert_eq!(last_heartbeat(&out).custom_mode, mode.custom_mode());
    }
    // A full custom_mode in param2.
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_DO_SET_MODE,
        p7(&[1.0, FlightMode::Rtl.custom_mode() as f32]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(ap.flight_mode(), FlightMode::Rtl);
    // Unknown mode, and Mission without a mission: denied with a reason.
    for (main, sub) in [(3.0, 0.0), (4.0, 4.0)] {
        let out = gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, main, sub]));
        assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
        assert_eq!(texts(&out).len(), 1);
    }
    assert_eq!(ap.flight_mode(), FlightMode::Rtl);
}

/// The (base_mode, main, sub) pymavlink 2.4.50's `px4_map` sends for each PX4 mode name
/// (MAVProxy's `mode NAME` and pymavlink's `set_mode(NAME)` with a MAV_AUTOPILOT_PX4 vehicle).
const PX4_MAP: [(&str, f32, f32, f32); 14] = [
    ("MANUAL", 81.0, 1.0, 0.0),
    ("STABILIZED", 81.0, 7.0, 0.0),
    ("ACRO", 65.0, 5.0, 0.0),
    ("RATTITUDE", 65.0, 8.0, 0.0),
    ("ALTCTL", 81.0, 2.0, 0.0),
    ("POSCTL", 81.0, 3.0, 0.0),
    ("LOITER", 29.0, 4.0, 3.0),
    ("MISSION", 29.0, 4.0, 4.0),
    ("RTL", 29.0, 4.0, 5.0),
    ("LAND", 29.0, 4.0, 6.0),
    ("RTGS", 29.0, 4.0, 7.0),
    ("FOLLOWME", 29.0, 4.0, 8.0),
    ("OFFBOARD", 29.0, 6.0, 0.0),
    ("TAKEOFF", 29.0, 4.0, 2.0),
];

#[test]
fn test_disarmed_every_stock_px4_name_selects_its_mode_or_is_refused_by_name() {
    let mut ap = disarmed_on_surface();
    // A mission, so that MISSION is selectable.
    upload(&mut ap, &mut Gcs::new(), &[(38.86701, 121.53101, 5.0)]);
    let mut gcs = Gcs::new();
    let ours = [
        ("LOITER", FlightMode::Hold),
        ("MISSION", FlightMode::Mission),
        ("RTL", FlightMode::Rtl),
        ("LAND", FlightMode::Land),
        ("OFFBOARD", FlightMode::Offboard),
        ("TAKEOFF", FlightMode::Takeoff),
    ];
    for (name, base, main, sub) in PX4_MAP {
        let before = ap.flight_mode();
        let out = gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[base, main, sub]));
        match ours.iter().find(|(n, _)| *n == name) {
            Some((_, mode)) => {
                assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED, "{name}");
                assert_eq!(ap.flight_mode(), *mode, "{name}");
                // The HEARTBEAT says it with the next step, decoding to the same PX4 name.
                let hb = last_heartbeat(&run(&mut ap, &fb_at(FLOAT, 0.0), 1.0));
                assert_eq!(hb.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);
                let (m, s) = ((hb.custom_mode >> 16) as u8, (hb.custom_mode >> 24) as u8);
                assert_eq!(flight_mode::px4_name(m, s), Some(name));
            }
            None => {
                // Refused, naming the mode; the mode stays.
                assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED, "{name}");
                assert_eq!(
                    texts(&out),
                    [std::format!("Mode {name} not supported")],
                    "{name}"
                );
                assert_eq!(ap.flight_mode(), before, "{name}");
            }
        }
    }
}

#[test]
fn test_disarmed_standard_modes_listed_current_and_settable() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    // CURRENT_MODE follows every HEARTBEAT.
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 1.0);
    let cm = out
        .iter()
        .find_map(|m| match m {
            MavMessage::CURRENT_MODE(c) => Some(c.clone()),
            _ => None,
        })
        .expect("CURRENT_MODE");
    assert_eq!(cm.custom_mode, FlightMode::Hold.custom_mode());
    assert_eq!(
        cm.standard_mode,
        MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD
    );
    // REQUEST_MESSAGE AVAILABLE_MODES (param2 0: all): ACK, then every mode once.
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[435.0, 0.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 0.02);
    let modes: Vec<_> = out
        .iter()
        .filter_map(|m| match m {
            MavMessage::AVAILABLE_MODES(a) => Some(a.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(modes.len(), FlightMode::ALL.len());
    for (i, a) in modes.iter().enumerate() {
        assert_eq!(a.mode_index as usize, i + 1);
        assert_eq!(a.number_modes as usize, FlightMode::ALL.len());
        let m = FlightMode::from_custom_mode(a.custom_mode).expect("one of ours");
        assert_eq!(a.standard_mode, m.standard_mode());
    }
    let named = |name: &str| modes.iter().any(|a| a.mode_name.to_str() == Ok(name));
    assert!(named("Hold") && named("Offboard"));
    // One by index; an index out of range is denied.
    gcs.command(&mut ap, MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[435.0, 3.0]));
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 0.02);
    let n = out
        .iter()
        .filter(|m| matches!(m, MavMessage::AVAILABLE_MODES(a) if a.mode_index == 3))
        .count();
    assert_eq!(n, 1);
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[435.0, 7.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
    // DO_SET_STANDARD_MODE: SAFE_RECOVERY is RTL; ALTITUDE_HOLD fails with a reason.
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_STANDARD_MODE, p7(&[5.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(ap.flight_mode(), FlightMode::Rtl);
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_STANDARD_MODE, p7(&[4.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_FAILED);
    assert_said(&out, |t| t == "Standard mode 4 not supported");
    assert_eq!(ap.flight_mode(), FlightMode::Rtl);
    // CURRENT_MODE on request, and with the HEARTBEAT of the change.
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[436.0]));
    assert!(out.iter().any(|m| matches!(m,
        MavMessage::CURRENT_MODE(c) if c.standard_mode == MavStandardMode::MAV_STANDARD_MODE_SAFE_RECOVERY)));
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[437.0]));
    assert!(out
        .iter()
        .any(|m| matches!(m, MavMessage::AVAILABLE_MODES_MONITOR(_))));
}

#[test]
fn test_land_start_with_landing_sequence_flies_it_in_mission_mode() {
    // GIVEN an armed hover with a mission: a waypoint, then the landing sequence (DO_LAND_START
    // marker, a waypoint, NAV_LAND)
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    upload_items(
        &mut ap,
        &mut gcs,
        &[
            (MavCmd::MAV_CMD_NAV_WAYPOINT, 38.86705, 121.531, 5.0),
            (MavCmd::MAV_CMD_DO_LAND_START, 0.0, 0.0, 0.0),
            (MavCmd::MAV_CMD_NAV_WAYPOINT, 38.86702, 121.531, 3.0),
            (MavCmd::MAV_CMD_NAV_LAND, 38.86702, 121.531, 0.0),
        ],
    );
    // WHEN DO_LAND_START is commanded
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_DO_LAND_START, [0.0; 7]);
    // THEN Mission mode from the marker, saying why
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(ap.flight_mode(), FlightMode::Mission);
    assert_said(&out, |t| t == "Mode MISSION: landing sequence");
    run(&mut ap, &fb_at(HOVER, 0.0), 0.5);
    assert!(ap.mission().executor().current_seq() >= 1);
}

#[test]
fn test_disarmed_ftp_requests_are_answered_to_the_sender() {
    // GIVEN a vehicle; WHEN a ground station opens @PARAM/param.pck, then asks for a file
    // there is none of
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    let ftp = |opcode: u8, path: &[u8]| {
        let mut payload = [0u8; 251];
        payload[2] = 7; // session
        payload[3] = opcode;
        payload[4] = path.len() as u8;
        payload[12..12 + path.len()].copy_from_slice(path);
        MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: 1,
            payload,
        })
    };
    let now = ap.vehicle.now_us;
    gcs.send(&mut ap, now, &ftp(4, b"@PARAM/param.pck"));
    gcs.send(&mut ap, now, &ftp(4, b"@SYS/nothing"));
    // THEN an ACK with the file's size, then a NAK (file not found), both to the sender
    let replies: Vec<_> = drain(&mut ap)
        .into_iter()
        .filter_map(|m| match m {
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => Some(f),
            _ => None,
        })
        .collect();
    assert_eq!(replies.len(), 2);
    for f in &replies {
        assert_eq!(
            (f.target_system, f.target_component),
            (GCS_SYS, gcs::COMPONENT_ID)
        );
        assert_eq!(f.payload[2], 7);
    }
    let size = u32::from_le_bytes([
        replies[0].payload[12],
        replies[0].payload[13],
        replies[0].payload[14],
        replies[0].payload[15],
    ]);
    let pck = param_protocol::ParamPck {
        with_defaults: false,
    };
    assert_eq!(
        (replies[0].payload[3], size as usize),
        (128, pck.len(ap.params()))
    );
    assert_eq!((replies[1].payload[3], replies[1].payload[12]), (129, 10));
}

#[test]
fn test_land_start_without_landing_sequence_lands_here() {
    // GIVEN an armed hover with no mission
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    // WHEN MAVProxy's `land` sends DO_LAND_START (target component 0)
    let now = ap.vehicle.now_us;
    gcs.send(
        &mut ap,
        now,
        &gcs::command_long(MavCmd::MAV_CMD_DO_LAND_START, [0.0; 7], 1, 0),
    );
    let out = drain(&mut ap);
    // THEN accepted: Land where it is, saying why
    assert_eq!(
        acks(&out),
        [(
            MavCmd::MAV_CMD_DO_LAND_START,
            MavResult::MAV_RESULT_ACCEPTED
        )]
    );
    assert_eq!(ap.flight_mode(), FlightMode::Land);
    assert_said(&out, |t| t == "Mode LAND: no landing sequence");
}

#[test]
fn test_any_unknown_command_unsupported() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_SERVO, p7(&[5.0, 1500.0]));
    assert_eq!(
        acks(&out),
        [(
            MavCmd::MAV_CMD_DO_SET_SERVO,
            MavResult::MAV_RESULT_UNSUPPORTED
        )]
    );
    // A command id the dialect does not know: still answered, from the raw bytes.
    let mut d = gcs.datagram(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_SERVO,
        target_system: 1,
        target_component: 1,
        param1: 1.0,
        ..Default::default()
    }));
    // Patch the command id (payload offset 10 + 28) and re-sign the CRC.
    let len = d[1] as usize;
    d[38..40].copy_from_slice(&65000u16.to_le_bytes());
    let crc = mavlink::calculate_crc(
        &d[1..10 + len],
        <COMMAND_LONG_DATA as mavlink::MessageData>::EXTRA_CRC,
    );
    d[10 + len..12 + len].copy_from_slice(&crc.to_le_bytes());
    let before = ap.link_stats();
    ap.handle_datagram(ap.vehicle.now_us, 0, &d);
    let mut buf = [0u8; 280];
    let n = ap.poll_transmit(&mut buf).unwrap();
    let f = wire::Frames::new(&buf[..n]).next().unwrap().unwrap();
    assert_eq!(f.msgid, 77);
    assert_eq!(u16::from_le_bytes([f.byte(0), f.byte(1)]), 65000);
    assert_eq!(f.byte(2), MavResult::MAV_RESULT_UNSUPPORTED as u8);
    assert_eq!((f.byte(8), f.byte(9)), (GCS_SYS, gcs::COMPONENT_ID));
    assert_eq!(ap.link_stats().frames_dropped, before.frames_dropped);
}

#[test]
fn test_armed_on_surface_takeoff_climbs_then_holds() {
    let mut ap = armed_on_surface();
    let mut gcs = Gcs::new();
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_NAV_TAKEOFF,
        p7(&[
            f32::NAN,
            f32::NAN,
            f32::NAN,
            f32::NAN,
            f32::NAN,
            f32::NAN,
            4.0,
        ]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(ap.flight_mode(), FlightMode::Takeoff);
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 1.0);
    let sp = setpoint(&ap);
    assert!(
        sp.position_enu_m[2] > 0.5 && sp.position_enu_m[2] < 1.5,
        "{sp:?}"
    );
    assert!(ap.status().motors_on);
    assert!(out.iter().any(|m| matches!(m, MavMessage::EXTENDED_SYS_STATE(e) if e.landed_state == MavLandedState::MAV_LANDED_STATE_TAKEOFF)));
    // The vehicle reaches 4 m: Hold there.
    let out = run(&mut ap, &fb_at([0.0, 0.0, 4.0], 0.0), 0.5);
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    assert_said(&out, |t| t == "Mode HOLD: takeoff complete");
    assert_eq!(setpoint(&ap).position_enu_m, [0.0, 0.0, 4.0]);
}

#[test]
fn test_armed_hover_takeoff_out_of_range_denied() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    for alt in [-2.0, 0.0, 1000.0] {
        let mut p = NAN7;
        p[6] = alt;
        let out = gcs.command(&mut ap, MavCmd::MAV_CMD_NAV_TAKEOFF, p);
        assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED, "{alt}");
        assert!(
            texts(&out)[0].starts_with("Takeoff denied"),
            "{:?}",
            texts(&out)
        );
    }
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
}

#[test]
fn test_armed_hover_land_descends_then_disarms_at_surface() {
    let mut ap = armed_hover();
    // pymavlink scripts send zeros for the unset location: land here.
    let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_NAV_LAND, [0.0; 7]);
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    let out = run(&mut ap, &fb_at(HOVER, 0.0), 1.0);
    assert!(setpoint(&ap).position_enu_m[2] < 2.5);
    assert!(out.iter().any(|m| matches!(m, MavMessage::EXTENDED_SYS_STATE(e) if e.landed_state == MavLandedState::MAV_LANDED_STATE_LANDING)));
    // Follow the descent to the surface; still for NAV_LAND_TIME: disarmed, back to Hold.
    let mut t_s = 0.0;
    while ap.is_armed() && t_s < 20.0 {
        let sp = setpoint(&ap);
        run(&mut ap, &fb_at(sp.position_enu_m, 0.0), 0.1);
        t_s += 0.1;
    }
    assert!(!ap.is_armed(), "landed and disarmed within 20 s");
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
}

#[test]
fn test_underwater_rtl_surfaces_first_then_returns() {
    let mut ap = armed_underwater();
    let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN7);
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    run(&mut ap, &fb_at(DEEP, core::f32::consts::PI), 0.1);
    // Straight up out of the water at the current point, to the RTL altitude.
    let sp = setpoint(&ap);
    assert_eq!(sp.position_enu_m, [3.0, 4.0, 5.0], "{sp:?}");
    // Out in the air at 5 m: fly home at 5 m.
    run(&mut ap, &fb_at([3.0, 4.0, 5.0], 0.0), 0.5);
    let sp = setpoint(&ap);
    assert!(
        sp.position_enu_m[0] < 3.0 && sp.position_enu_m[1] < 4.0,
        "{sp:?}"
    );
    assert!((sp.position_enu_m[2] - 5.0).abs() < 1e-3);
}

#[test]
fn test_any_set_message_interval_honoured() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        p7(&[30.0, 20_000.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 2.0);
    let n = out
        .iter()
        .filter(|m| matches!(m, MavMessage::ATTITUDE(_)))
        .count();
    assert!((99..=101).contains(&n), "{n} ATTITUDE in 2 s at 50 Hz");
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        p7(&[30.0, -1.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 2.0);
    assert_eq!(
        out.iter()
            .filter(|m| matches!(m, MavMessage::ATTITUDE(_)))
            .count(),
        0
    );
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        p7(&[30.0, -7.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
    assert_eq!(texts(&out).len(), 1);
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        p7(&[9999.0, 1000.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_UNSUPPORTED);
}

#[test]
fn test_any_request_message_autopilot_version_and_home() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[148.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    let caps = out
        .iter()
        .find_map(|m| match m {
            MavMessage::AUTOPILOT_VERSION(v) => Some(v.capabilities),
            _ => None,
        })
        .unwrap();
    for c in [
        MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT,
        MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
        MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2,
        MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
    ] {
        assert!(caps.contains(c));
    }
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
        p7(&[1.0]),
    );
    assert!(out
        .iter()
        .any(|m| matches!(m, MavMessage::AUTOPILOT_VERSION(_))));
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[242.0]));
    let home = out
        .iter()
        .find_map(|m| match m {
            MavMessage::HOME_POSITION(h) => Some(h.clone()),
            _ => None,
        })
        .unwrap();
    assert_eq!(
        (home.latitude, home.longitude, home.altitude),
        (388_670_000, 1_215_310_000, 0)
    );
    // Any stream, on request.
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[291.0]));
    assert!(out.iter().any(|m| matches!(m, MavMessage::ESC_STATUS(_))));
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[f32::NAN]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
}

#[test]
fn test_disarmed_set_home_out_of_range_denied() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_DO_SET_HOME,
        p7(&[0.0, f32::NAN, f32::NAN, f32::NAN, 95.0, 121.531, 0.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_DO_SET_HOME,
        p7(&[0.0, f32::NAN, f32::NAN, f32::NAN, 39.5, 121.531, 0.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED, "70 km away");
    assert_eq!(ap.home_enu_m(), [0.0; 3]);
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_DO_SET_HOME,
        p7(&[0.0, f32::NAN, f32::NAN, f32::NAN, 38.8671, 121.531, 0.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert!(
        (ap.home_enu_m()[1] - 11.13).abs() < 0.1,
        "{:?}",
        ap.home_enu_m()
    );
    assert!(out
        .iter()
        .any(|m| matches!(m, MavMessage::HOME_POSITION(_))));
}

// ---------------------------------------------------------------- parameters

#[test]
fn test_any_param_list_count_index_and_types() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    gcs.send(
        &mut ap,
        0,
        &MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
        }),
    );
    let out = drain(&mut ap);
    let values: Vec<_> = out
        .iter()
        .filter_map(|m| match m {
            MavMessage::PARAM_VALUE(p) => Some(p.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(values.len(), crate::params::COUNT);
    for (i, v) in values.iter().enumerate() {
        assert_eq!(v.param_index as usize, i);
        assert_eq!(v.param_count as usize, crate::params::COUNT);
        let def = &crate::params::TABLE[i];
        assert_eq!(v.param_id.to_str().unwrap(), def.name);
        let decoded = param_protocol::decode_value(v.param_type, v.param_value);
        assert_eq!(decoded, def.default, "{}", def.name);
    }
}

#[test]
fn test_any_param_set_and_refusal() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    let set = |name: &str, value: f32, ty: MavParamType| {
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_type: ty,
        })
    };
    gcs.send(
        &mut ap,
        0,
        &set(
            "FS_LINK_ACT",
            f32::from_bits(1),
            MavParamType::MAV_PARAM_TYPE_INT32,
        ),
    );
    let out = drain(&mut ap);
    let v = out.iter().find_map(|m| match m {
        MavMessage::PARAM_VALUE(p) => Some(p.param_value.to_bits()),
        _ => None,
    });
    assert_eq!(v, Some(1));
    assert_eq!(ap.params().get(Param::FS_LINK_ACT), 1.0);
    assert!(ap.take_params_dirty());
    assert!(!ap.take_params_dirty());
    // Out of range: the old value echoed, a STATUSTEXT, nothing persisted.
    gcs.send(
        &mut ap,
        0,
        &set("MIS_MAX_DEPTH", 5000.0, MavParamType::MAV_PARAM_TYPE_REAL32),
    );
    let out = drain(&mut ap);
    let v = out.iter().find_map(|m| match m {
        MavMessage::PARAM_VALUE(p) => Some(p.param_value),
        _ => None,
    });
    assert_eq!(v, Some(10.0));
    assert_eq!(texts(&out).len(), 1);
    assert!(!ap.take_params_dirty());
    // Read back by name.
    gcs.send(
        &mut ap,
        0,
        &MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 1,
            param_id: "NAV_RTL_ALT".into(),
        }),
    );
    let out = drain(&mut ap);
    assert!(out
        .iter()
        .any(|m| matches!(m, MavMessage::PARAM_VALUE(p) if p.param_value == 5.0)));
}

// ---------------------------------------------------------------- malformed input

#[test]
fn test_any_malformed_datagrams_dropped_counted_and_harmless() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    let arm = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 1.0,
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    let good = gcs.datagram(&arm);
    let before = ap.link_stats();
    // Garbage, truncated, bad CRC, wrong target system, wrong target component.
    ap.handle_datagram(0, 0, b"hello, vehicle");
    ap.handle_datagram(0, 0, &good[..good.len() - 3]);
    let mut bad = good.clone();
    let n = bad.len();
    bad[n - 1] ^= 0x5A;
    ap.handle_datagram(0, 0, &bad);
    let mut other = arm.clone();
    if let MavMessage::COMMAND_LONG(c) = &mut other {
        c.target_system = 42;
    }
    let d = gcs.datagram(&other);
    ap.handle_datagram(0, 0, &d);
    if let MavMessage::COMMAND_LONG(c) = &mut other {
        c.target_system = 1;
        c.target_component = 154;
    }
    let d = gcs.datagram(&other);
    ap.handle_datagram(0, 0, &d);
    ap.handle_datagram(0, 0, &[]);
    let stats = ap.link_stats();
    assert_eq!(stats.frames_dropped - before.frames_dropped, 5);
    assert_eq!(stats.frames_received, before.frames_received);
    assert!(drain(&mut ap).is_empty(), "nothing answered");
    assert!(!ap.is_armed());
    // A ground station sees them dropped and counted in SYS_STATUS.
    let sys_status = |msgs: &[MavMessage]| {
        msgs.iter()
            .rev()
            .find_map(|m| match m {
                MavMessage::SYS_STATUS(d) => Some((d.errors_comm, d.drop_rate_comm)),
                _ => None,
            })
            .expect("a SYS_STATUS")
    };
    let (errors, rate) = sys_status(&run(&mut ap, &fb_at(FLOAT, 0.0), 1.0));
    assert_eq!(u32::from(errors), stats.frames_dropped);
    let total = stats.frames_dropped + stats.frames_received;
    assert_eq!(
        u32::from(rate),
        stats.frames_dropped * 10_000 / total,
        "{errors} dropped of {total}"
    );
    // The good frame still works afterwards.
    ap.handle_datagram(0, 0, &good);
    assert!(ap.is_armed());
}

#[test]
fn test_any_timesync_and_ping_answered() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    gcs.send(
        &mut ap,
        0,
        &MavMessage::TIMESYNC(TIMESYNC_DATA {
            tc1: 0,
            ts1: 123_456,
            target_system: 0,
            target_component: 0,
        }),
    );
    gcs.send(
        &mut ap,
        0,
        &MavMessage::PING(PING_DATA {
            time_usec: 42,
            seq: 7,
            target_system: 0,
            target_component: 0,
        }),
    );
    let out = drain(&mut ap);
    assert!(out.iter().any(|m| matches!(m, MavMessage::TIMESYNC(t) if t.ts1 == 123_456 && t.tc1 == ap.vehicle.now_us as i64 * 1000 && t.target_system == GCS_SYS)));
    assert!(out.iter().any(|m| matches!(m, MavMessage::PING(p) if p.seq == 7 && p.time_usec == 42 && p.target_system == GCS_SYS && p.target_component == gcs::COMPONENT_ID)));
}

// ---------------------------------------------------------------- failsafes and offboard

#[test]
fn test_armed_hover_link_loss_triggers_rtl() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    let t = ap.vehicle.now_us;
    gcs.heartbeat(&mut ap, t);
    // FS_LINK_TIMEOUT is 10 s; heartbeats every second keep the link.
    for _ in 0..12 {
        run(&mut ap, &fb_at(HOVER, 0.0), 1.0);
        let t = ap.vehicle.now_us;
        gcs.heartbeat(&mut ap, t);
    }
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    let out = run(&mut ap, &fb_at(HOVER, 0.0), 11.0);
    assert_eq!(ap.flight_mode(), FlightMode::Rtl);
    assert!(
        texts(&out).iter().any(|t| t == "Link lost: failsafe RTL"),
        "{:?}",
        texts(&out)
    );
    assert_eq!(
        last_heartbeat(&out).system_status,
        MavState::MAV_STATE_CRITICAL
    );
    let t = ap.vehicle.now_us;
    gcs.heartbeat(&mut ap, t);
    assert!(texts(&drain(&mut ap)).iter().any(|t| t == "Link regained"));
}

/// Step for `seconds` of simulated time while the host's link clock advances `link_per_sim` as
/// fast (1e-2: a SITL at 100x).
fn run_with_link_clock(ap: &mut Autopilot, fb: &Feedback, seconds: f32, link_per_sim: f64) {
    let n = (seconds * 1e6 / STEP_US as f32) as u64;
    for _ in 0..n {
        let t = ap.vehicle.now_us + STEP_US;
        ap.set_link_time((t as f64 * link_per_sim) as u64);
        ap.step(t, fb);
        drain(ap);
    }
}

#[test]
fn test_armed_hover_link_loss_is_timed_by_the_host_link_clock() {
    // GIVEN an armed hover whose host runs at 100x, a ground station heard once
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    let t = ap.vehicle.now_us;
    ap.set_link_time(t / 100);
    gcs.heartbeat(&mut ap, t);
    // WHEN 9 s of link time pass (900 s simulated): THEN the link is kept
    run_with_link_clock(&mut ap, &fb_at(HOVER, 0.0), 900.0, 1e-2);
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    assert!(!ap.status().link_lost);
    // WHEN link time passes FS_LINK_TIMEOUT (10 s): THEN link loss, RTL
    run_with_link_clock(&mut ap, &fb_at(HOVER, 0.0), 200.0, 1e-2);
    assert_eq!(ap.flight_mode(), FlightMode::Rtl);
    assert!(ap.status().link_lost);
}

#[test]
fn test_armed_hover_host_link_clock_stalled_never_loses_the_link() {
    // GIVEN an armed hover, a ground station heard once, and a host clock that stands still
    // (an infinite speedup: no wall time passes between steps)
    let mut ap = armed_hover();
    ap.set_link_time(5_000_000);
    let t = ap.vehicle.now_us;
    Gcs::new().heartbeat(&mut ap, t);
    // WHEN a long simulated time passes
    run_with_link_clock(&mut ap, &fb_at(HOVER, 0.0), 60.0, 0.0);
    // THEN the link is kept: simulated time never counts as link time once the host gives one
    run(&mut ap, &fb_at(HOVER, 0.0), 1.0);
    assert!(!ap.status().link_lost);
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
}

#[test]
fn test_armed_hover_no_gcs_heartbeat_never_link_loss() {
    let mut ap = armed_hover();
    run(&mut ap, &fb_at(HOVER, 0.0), 30.0);
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
}

fn local_setpoint(ned: [f32; 3]) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        x: ned[0],
        y: ned[1],
        z: ned[2],
        type_mask: PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VZ_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
        target_system: 1,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    })
}

#[test]
fn test_armed_hover_offboard_follows_then_times_out_to_hold() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    let (main, sub) = FlightMode::Offboard.px4_main_sub();
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_DO_SET_MODE,
        p7(&[1.0, main as f32, sub as f32]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    // North 4 m, east 0, up 2.5 m (NED z = -2.5): ENU (0, 4, 2.5), approached at cruise speed.
    for _ in 0..20 {
        let t = ap.vehicle.now_us;
        gcs.send(&mut ap, t, &local_setpoint([4.0, 0.0, -2.5]));
        run(&mut ap, &fb_at(HOVER, 0.0), 0.1);
    }
    assert_eq!(ap.flight_mode(), FlightMode::Offboard);
    let sp = setpoint(&ap);
    assert!(
        sp.position_enu_m[1] > 1.5 && sp.position_enu_m[1] < 2.5,
        "{sp:?}"
    );
    assert!(sp.position_enu_m[0].abs() < 1e-3);
    // Setpoints stop: Hold after FS_OFFB_TIMEOUT (1 s).
    let out = run(&mut ap, &fb_at([0.0, 2.0, 2.5], 0.0), 1.5);
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    assert_said(&out, |t| t.starts_with("Offboard setpoints lost"));
}

#[test]
fn test_armed_hover_offboard_target_below_surface_reports_entry() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 6.0, 0.0]));
    // 2 m under water straight below; the vehicle is already low, inside the layer.
    let mut out = Vec::new();
    for _ in 0..10 {
        let t = ap.vehicle.now_us;
        gcs.send(&mut ap, t, &local_setpoint([0.0, 0.0, 2.0]));
        out.extend(run(&mut ap, &fb_at([0.0, 0.0, 0.2], 0.0), 0.1));
    }
    assert_said(&out, |t| t == "entering water: slowing rotors");
    assert_eq!(ap.status().medium, MediumMode::EntryDecel);
}

#[test]
fn test_armed_hover_offboard_target_beyond_depth_limit_refused() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 6.0, 0.0]));
    let t = ap.vehicle.now_us;
    gcs.send(&mut ap, t, &local_setpoint([0.0, 0.0, 50.0]));
    let out = drain(&mut ap);
    assert_said(&out, |t| {
        t.starts_with("Offboard target refused: depth 50.0 m")
    });
}

// ---------------------------------------------------------------- missions

fn upload(ap: &mut Autopilot, gcs: &mut Gcs, items: &[(f64, f64, f32)]) {
    let items: Vec<_> = items
        .iter()
        .map(|&(lat, lon, alt)| (MavCmd::MAV_CMD_NAV_WAYPOINT, lat, lon, alt))
        .collect();
    upload_items(ap, gcs, &items);
}

/// Upload (command, lat, lon, relative alt) items.
fn upload_items(ap: &mut Autopilot, gcs: &mut Gcs, items: &[(MavCmd, f64, f64, f32)]) {
    gcs.send(
        ap,
        ap.vehicle.now_us,
        &MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: items.len() as u16,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }),
    );
    for (seq, &(command, lat, lon, alt)) in items.iter().enumerate() {
        let out = drain(ap);
        assert!(
            out.iter()
                .any(|m| matches!(m, MavMessage::MISSION_REQUEST_INT(r) if r.seq as usize == seq)),
            "request {seq}: {out:?}"
        );
        gcs.send(
            ap,
            ap.vehicle.now_us,
            &MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                seq: seq as u16,
                command,
                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                x: (lat * 1e7) as i32,
                y: (lon * 1e7) as i32,
                z: alt,
                target_system: 1,
                target_component: 1,
                autocontinue: 1,
                current: (seq == 0) as u8,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                param2: 0.5,
                ..Default::default()
            }),
        );
    }
    let out = drain(ap);
    assert!(
        out.iter().any(|m| matches!(m, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)),
        "{out:?}"
    );
}

#[test]
fn test_uploaded_mission_marks_the_plan_for_the_host_and_restores_into_a_new_autopilot() {
    // GIVEN a mission uploaded and acknowledged
    let mut ap = disarmed_on_surface();
    assert_eq!(ap.take_plans_dirty(), 0);
    upload(
        &mut ap,
        &mut Gcs::new(),
        &[(38.8671, 121.531, 2.5), (38.8671, 121.531, -2.0)],
    );
    // THEN the host is told once that the mission changed
    let bit = crate::mission::service::plan_bit(PlanKind::Mission);
    assert_eq!(ap.take_plans_dirty(), bit);
    assert_eq!(ap.take_plans_dirty(), 0);
    // AND its items, restored into a freshly booted autopilot, are the same plan
    let items: Vec<_> = ap.plan_items(PlanKind::Mission).copied().collect();
    let mut again = disarmed_on_surface();
    again.restore_plan(PlanKind::Mission, &items, 0).unwrap();
    assert_eq!(
        again.mission().store().items(),
        ap.mission().store().items()
    );
    // AND a restore is not a change to persist
    assert_eq!(again.take_plans_dirty(), 0);
    // AND a plan the firmware refuses (a waypoint 5 km away) changes nothing
    let mut far = items[0];
    far.x += 500_000_000;
    let mut empty = disarmed_on_surface();
    assert!(empty.restore_plan(PlanKind::Mission, &[far], 0).is_err());
    assert_eq!(empty.mission().store().len(), 0);
}

#[test]
fn test_armed_hover_mission_runs_to_complete_then_holds() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    // Two waypoints ~11 m north: one in air, one 2 m under water.
    upload(
        &mut ap,
        &mut gcs,
        &[(38.8671, 121.531, 2.5), (38.8671, 121.531, -2.0)],
    );
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 4.0, 4.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    let out = run(&mut ap, &fb_at(HOVER, 0.0), 1.0);
    assert!(out.iter().any(|m| matches!(m, MavMessage::MISSION_CURRENT(c) if c.seq == 0 && c.mission_state == MissionState::MISSION_STATE_ACTIVE && c.mission_mode == 1)));
    assert!(setpoint(&ap).position_enu_m[1] > 0.5, "heading north");
    // At the first waypoint: reached, current 1.
    let wp0 = [0.0, 11.13, 2.5];
    let out = run(&mut ap, &fb_at(wp0, 0.0), 0.5);
    assert!(
        out.iter()
            .any(|m| matches!(m, MavMessage::MISSION_ITEM_REACHED(r) if r.seq == 0)),
        "{:?}",
        texts(&out)
    );
    // The second is under water below: the controller is handed the goal.
    let sp = setpoint(&ap);
    assert!((sp.position_enu_m[2] - -2.0).abs() < 1e-3, "{sp:?}");
    // Under water at it: complete, then Hold there, armed.
    let wp1 = [0.0, 11.13, -2.0];
    let out = run(&mut ap, &fb_at(wp1, core::f32::consts::PI), 1.0);
    assert!(out
        .iter()
        .any(|m| matches!(m, MavMessage::MISSION_ITEM_REACHED(r) if r.seq == 1)));
    assert!(out.iter().any(|m| matches!(m, MavMessage::MISSION_CURRENT(c) if c.mission_state == MissionState::MISSION_STATE_COMPLETE)));
    assert!(texts(&out).iter().any(|t| t == "Mission complete"));
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    assert!(ap.is_armed());
}

#[test]
fn test_armed_hover_mission_rtl_item_returns_to_the_home_set() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    // Home moved ~11 m north of the origin (the boot position).
    let out = gcs.command(
        &mut ap,
        MavCmd::MAV_CMD_DO_SET_HOME,
        p7(&[0.0, 0.0, 0.0, 0.0, 38.8671, 121.531, 0.0]),
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    let home = ap.home_enu_m();
    assert!((home[1] - 11.13).abs() < 0.05, "{home:?}");
    upload_items(
        &mut ap,
        &mut gcs,
        &[(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, 0.0, 0.0, 0.0)],
    );
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 4.0, 4.0]));
    // Floating still at the origin: not home, the item goes on.
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 3.0);
    assert!(
        !out.iter()
            .any(|m| matches!(m, MavMessage::MISSION_ITEM_REACHED(_))),
        "RTL judged complete at the origin: {:?}",
        texts(&out)
    );
    assert_eq!(ap.flight_mode(), FlightMode::Mission);
    // Floating at the home set: reached, complete, disarmed.
    let out = run(&mut ap, &fb_at([home[0], home[1], -0.05], 0.0), 3.0);
    assert!(
        out.iter()
            .any(|m| matches!(m, MavMessage::MISSION_ITEM_REACHED(r) if r.seq == 0)),
        "{:?}",
        texts(&out)
    );
    assert!(!ap.is_armed(), "{:?}", texts(&out));
}

#[test]
fn test_disarmed_mission_start_without_mission_denied() {
    let mut ap = disarmed_on_surface();
    let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_MISSION_START, p7(&[0.0, 0.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
    assert_eq!(texts(&out), ["Mission start denied: no mission"]);
}

// ---------------------------------------------------------------- faults (issue 5)

fn inject(
    ap: &mut Autopilot,
    gcs: &mut Gcs,
    unit: FailureUnit,
    kind: FailureType,
    instance: f32,
) -> Vec<MavMessage> {
    gcs.command(
        ap,
        MavCmd::MAV_CMD_INJECT_FAILURE,
        p7(&[unit as u32 as f32, kind as u32 as f32, instance]),
    )
}

#[test]
fn test_armed_hover_inject_motor_and_servo_failures() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    assert!(ap.sim_settings().is_nominal());
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR,
        FailureType::FAILURE_TYPE_OFF,
        2.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(ap.sim_settings().motor_thrust_factor, [1.0, 0.0, 1.0, 1.0]);
    assert_eq!(ap.params().get(Param::SIM_MOT2_FACT), 0.0);
    assert!(!ap.take_params_dirty(), "faults are not persisted");
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SYSTEM_SERVO,
        FailureType::FAILURE_TYPE_STUCK,
        0.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert!(ap.sim_settings().arm_stuck);
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR,
        FailureType::FAILURE_TYPE_OFF,
        7.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SENSOR_GYRO,
        FailureType::FAILURE_TYPE_OFF,
        0.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_UNSUPPORTED);
    assert_said(&out, |t| {
        t == "INJECT_FAILURE: SENSOR_GYRO not simulated (flies on the true state)"
    });
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR,
        FailureType::FAILURE_TYPE_GARBAGE,
        0.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_UNSUPPORTED);
    assert_said(&out, |t| {
        t == "INJECT_FAILURE: SYSTEM_MOTOR type GARBAGE not simulated (OK, OFF, WRONG)"
    });
    // Back to healthy.
    inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR,
        FailureType::FAILURE_TYPE_OK,
        0.0,
    );
    inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SYSTEM_SERVO,
        FailureType::FAILURE_TYPE_OK,
        0.0,
    );
    assert!(ap.sim_settings().is_nominal());
}

/// The GPS_RAW_INT fix type and satellite count among `out`, the last one.
fn last_fix(out: &[MavMessage]) -> Option<(GpsFixType, u8)> {
    out.iter().rev().find_map(|m| match m {
        MavMessage::GPS_RAW_INT(g) => Some((g.fix_type, g.satellites_visible)),
        _ => None,
    })
}

#[test]
fn test_armed_hover_gps_failure_lands_and_restores() {
    // GIVEN a hover
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    // WHEN the GPS is failed: the parameter the host reads is set
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SENSOR_GPS,
        FailureType::FAILURE_TYPE_OFF,
        0.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert!(ap.sim_settings().gps_off && !ap.sim_settings().is_nominal());
    assert_eq!(
        ap.modes.mode(),
        FlightMode::Hold,
        "nothing until the sensor says so"
    );
    // AND the host reports no fix: the telemetry shows none and the vehicle lands
    let no_fix = crate::sensors::Sensors {
        gps_fix: false,
        ..crate::sensors::Sensors::at_rest()
    };
    ap.sense(&no_fix);
    let out = run(&mut ap, &fb_at(HOVER, 0.0), 1.0);
    assert_said(&out, |t| t == "GPS lost: surface and disarm");
    assert_eq!(ap.modes.mode(), FlightMode::Land);
    assert_eq!(last_fix(&out), Some((GpsFixType::GPS_FIX_TYPE_NO_FIX, 0)));
    let health = out.iter().rev().find_map(|m| match m {
        MavMessage::SYS_STATUS(s) => Some(s.onboard_control_sensors_health),
        _ => None,
    });
    assert!(!health
        .unwrap()
        .contains(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS));
    // Said once per loss.
    let out = run(&mut ap, &fb_at(HOVER, 0.0), 1.0);
    assert!(!texts(&out).iter().any(|t| t.starts_with("GPS lost")));
    // THEN restored: a fix again, said, the mode kept
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SENSOR_GPS,
        FailureType::FAILURE_TYPE_OK,
        0.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert!(ap.sim_settings().is_nominal());
    ap.sense(&crate::sensors::Sensors::at_rest());
    let out = run(&mut ap, &fb_at(HOVER, 0.0), 1.0);
    assert_said(&out, |t| t == "GPS regained");
    assert_eq!(
        last_fix(&out).map(|f| f.0),
        Some(GpsFixType::GPS_FIX_TYPE_3D_FIX)
    );
    assert_eq!(ap.modes.mode(), FlightMode::Land);
    // Types a GPS does not simulate are refused, naming those it does.
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SENSOR_GPS,
        FailureType::FAILURE_TYPE_STUCK,
        0.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_UNSUPPORTED);
    assert_said(&out, |t| {
        t.contains("SENSOR_GPS type STUCK not simulated (OK, OFF)")
    });
}

#[test]
fn test_disarmed_no_gps_fix_refuses_arming() {
    let mut ap = disarmed_on_surface();
    ap.sense(&crate::sensors::Sensors {
        gps_fix: false,
        ..crate::sensors::Sensors::at_rest()
    });
    let out = run(&mut ap, &fb_at([0.0, 0.0, -0.05], 0.0), 0.1);
    assert_said(&out, |t| t == "GPS lost: no fix");
    let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p7(&[1.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
    assert_said(&out, |t| t == "Arming denied: no GPS fix");
}

#[test]
fn test_disarmed_gyro_and_level_calibration_complete_the_rest_refused() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    let cal = MavCmd::MAV_CMD_PREFLIGHT_CALIBRATION;
    for (params, sensor) in [
        ([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "gyro"),
        (p7(&[0.0, 0.0, 0.0, 0.0, 2.0]), "level"),
    ] {
        let out = gcs.command(&mut ap, cal, params);
        assert_eq!(acks(&out), [(cal, MavResult::MAV_RESULT_ACCEPTED)]);
        assert_eq!(
            texts(&out),
            [
                std::format!("[cal] calibration started: 2 {sensor}"),
                std::string::String::from("[cal] progress <100>"),
                std::format!("[cal] calibration done: {sensor}"),
            ]
        );
        // The ACK first, then the texts (MAVSDK waits for both).
        assert!(matches!(out[0], MavMessage::COMMAND_ACK(_)));
    }
    for (params, why) in [
        (
            p7(&[0.0, 1.0]),
            "magnetometer needs the vehicle turned by hand",
        ),
        (
            p7(&[0.0, 0.0, 0.0, 0.0, 1.0]),
            "accelerometer needs the vehicle turned by hand",
        ),
        (p7(&[0.0, 0.0, 0.0, 1.0]), "no RC receiver"),
    ] {
        let out = gcs.command(&mut ap, cal, params);
        assert_eq!(acks(&out), [(cal, MavResult::MAV_RESULT_UNSUPPORTED)]);
        assert_said(&out, |t| t.contains(why));
    }
    let out = gcs.command(&mut ap, cal, p7(&[1.0, 0.0, 0.0, 0.0, 2.0]));
    assert_said(&out, |t| t.contains("one calibration at a time"));
    let mut ap = armed_hover();
    let out = gcs.command(&mut ap, cal, p7(&[1.0]));
    assert_eq!(acks(&out), [(cal, MavResult::MAV_RESULT_DENIED)]);
    assert_said(&out, |t| t == "Calibration denied: armed");
}

#[test]
fn test_disarmed_imu_streams_on_request_with_gravity_and_depth() {
    let mut ap = disarmed_on_surface();
    let mut gcs = Gcs::new();
    for id in [105.0, 26.0, 27.0] {
        let out = gcs.command(
            &mut ap,
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            p7(&[id, 100_000.0]),
        );
        assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    }
    // Floating 2 m deep, still: the accelerometer reads -g on z (FRD), as PX4 reports it.
    let out = run(
        &mut ap,
        &fb_at([0.0, 0.0, -2.0], core::f32::consts::PI),
        1.0,
    );
    let hr: Vec<_> = out
        .iter()
        .filter_map(|m| match m {
            MavMessage::HIGHRES_IMU(h) => Some(h.clone()),
            _ => None,
        })
        .collect();
    assert!((9..=11).contains(&hr.len()), "{}", hr.len());
    let h = hr.last().unwrap();
    assert!(
        (h.zacc + telemetry::GRAVITY_M_S2).abs() < 1e-4 && h.xacc == 0.0,
        "{h:?}"
    );
    assert!((h.abs_pressure - telemetry::pressure_hpa(-2.0)).abs() < 1e-3);
    assert!(
        (h.abs_pressure - 1013.25 - 196.133).abs() < 0.01,
        "{}",
        h.abs_pressure
    );
    // The field points north and down: x (forward = east here) ~0, z down positive.
    assert!(h.zmag > 0.4 && h.xmag.abs() < 1e-3, "{h:?}");
    let scaled = out.iter().rev().find_map(|m| match m {
        MavMessage::SCALED_IMU(s) => Some(s.clone()),
        _ => None,
    });
    assert_eq!(scaled.unwrap().zacc, -1000);
    assert!(out.iter().any(|m| matches!(m, MavMessage::RAW_IMU(_))));
}

#[test]
fn test_armed_hover_injected_link_blackout_starts_late_and_ends() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL,
        FailureType::FAILURE_TYPE_OFF,
        0.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert!(!ap.sim_settings().link_blackout, "the ACK gets out first");
    run(&mut ap, &fb_at(HOVER, 0.0), 0.3);
    assert!(ap.sim_settings().link_blackout);
    let out = run(&mut ap, &fb_at(HOVER, 0.0), 30.0);
    assert!(!ap.sim_settings().link_blackout);
    assert_eq!(ap.params().get(Param::SIM_LINK_OUT), 0.0);
    // Announced a little after the end, once the host has seen the link back.
    assert!(!texts(&out).iter().any(|t| t.contains("blackout over")));
    let out = run(&mut ap, &fb_at(HOVER, 0.0), 0.5);
    assert!(texts(&out).iter().any(|t| t == "SIM: link blackout over"));
}

/// Step for `seconds` behind a host that re-reads `sim_settings()` every `refresh_steps` steps
/// and drops what it sends while its copy says the link is dark; returns what got out.
fn run_behind_link(
    ap: &mut Autopilot,
    fb: &Feedback,
    seconds: f32,
    refresh_steps: u64,
) -> Vec<MavMessage> {
    let mut out = Vec::new();
    let mut dark = ap.sim_settings().link_blackout;
    let n = (seconds * 1e6 / STEP_US as f32) as u64;
    for k in 0..n {
        let t = ap.vehicle.now_us + STEP_US;
        ap.step(t, fb);
        let sent = drain(ap);
        if !dark {
            out.extend(sent);
        }
        if k % refresh_steps == 0 {
            dark = ap.sim_settings().link_blackout;
        }
    }
    out
}

#[test]
fn test_armed_hover_link_blackout_over_notice_gets_out_after_the_blackout() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    let now = ap.vehicle.now_us;
    gcs.send(
        &mut ap,
        now,
        &MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 2.0,
            target_system: 1,
            target_component: 1,
            param_id: "SIM_LINK_OUT_S".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }),
    );
    let out = inject(
        &mut ap,
        &mut gcs,
        FailureUnit::FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL,
        FailureType::FAILURE_TYPE_OFF,
        0.0,
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    let fb = fb_at(HOVER, 0.0);
    let during = run_behind_link(&mut ap, &fb, 2.1, 10);
    assert!(ap.sim_settings().link_blackout, "still dark at 2.1 s");
    let after = run_behind_link(&mut ap, &fb, 1.0, 10);
    assert!(!ap.sim_settings().link_blackout);
    assert!(
        !texts(&during).iter().any(|t| t.contains("blackout over")),
        "{:?}",
        texts(&during)
    );
    let got = texts(&after);
    assert_eq!(
        got.iter()
            .filter(|t| *t == "SIM: link blackout over")
            .count(),
        1,
        "the notice reaches the ground station once: {got:?}"
    );
}

#[test]
fn test_armed_hover_loss_of_control_stops_motors() {
    let mut ap = armed_hover();
    let mut fb = fb_at(HOVER, 0.0);
    fb.euler_rad = [1.4, 0.0, 0.0];
    let out = run(&mut ap, &fb, 0.3);
    assert!(ap.is_armed(), "brief excursions are tolerated");
    let out2 = run(&mut ap, &fb, 0.5);
    assert!(!ap.is_armed());
    let all: Vec<_> = out.into_iter().chain(out2).collect();
    assert_said(&all, |t| t.starts_with("Loss of control (tilt 80 deg)"));
}

#[test]
fn test_armed_hover_crossing_that_keeps_failing_is_abandoned() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 6.0, 0.0]));
    // In the layer, target 2 m below, but the rotors never slow down: ENTRY_DECEL times out.
    let mut fb = fb_at([0.0, 0.0, 0.2], 0.0);
    fb.rotor_omega_rad_s = [300.0; 4];
    let mut out = Vec::new();
    for _ in 0..80 {
        let t = ap.vehicle.now_us;
        gcs.send(&mut ap, t, &local_setpoint([0.0, 0.0, 2.0]));
        out.extend(run(&mut ap, &fb, 0.5));
        if ap.flight_mode() == FlightMode::Hold {
            break;
        }
    }
    let texts = texts(&out);
    assert_eq!(
        texts
            .iter()
            .filter(|t| t.starts_with("crossing failed in ENTRY_DECEL"))
            .count(),
        2,
        "{texts:?}"
    );
    assert!(
        texts
            .iter()
            .any(|t| t == "Crossing failed 2 times: holding"),
        "{texts:?}"
    );
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    assert!(
        setpoint(&ap).position_enu_m[2] >= 0.0,
        "held on the air side"
    );
    // Floating with the motors off from then on: past the retry delay, no new attempt.
    let fb = fb_at(FLOAT, 0.0);
    let out = run(&mut ap, &fb, 8.0);
    assert!(ap.is_armed());
    assert!(!ap.status().motors_on, "motors back on after giving up");
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    let later = self::texts(&out);
    assert!(
        !later.iter().any(|t| t.contains("entering water")),
        "{later:?}"
    );
}

#[test]
fn test_armed_on_surface_stuck_arms_flip_abandoned_then_floats_motors_off() {
    // The stuck arm servo of the flight suite: floating, told to dive, the arms never move.
    let mut ap = armed_on_surface();
    let mut gcs = Gcs::new();
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 6.0, 0.0]));
    let fb = fb_at(FLOAT, 0.0);
    let mut out = Vec::new();
    for _ in 0..80 {
        let t = ap.vehicle.now_us;
        gcs.send(&mut ap, t, &local_setpoint([0.0, 0.0, 2.0]));
        out.extend(run(&mut ap, &fb, 0.5));
        if ap.flight_mode() == FlightMode::Hold {
            break;
        }
    }
    let got = texts(&out);
    let tries = ap.params().get(Param::NAV_CROSS_TRIES) as usize;
    let flips = got
        .iter()
        .filter(|t| t.starts_with("Mode ENTRY_FLIP -> SURFACE: timeout"))
        .count();
    assert_eq!(flips, tries, "{got:?}");
    let abandoned = got
        .iter()
        .position(|t| t == "Crossing failed 2 times: holding")
        .unwrap_or_else(|| panic!("{got:?}"));
    let last_flip = got
        .iter()
        .rposition(|t| t.starts_with("Mode ENTRY_FLIP -> SURFACE"))
        .unwrap();
    assert!(abandoned > last_flip, "{got:?}");
    assert!(
        !got[abandoned..].iter().any(|t| t.contains("retry")),
        "{got:?}"
    );
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    let out = run(&mut ap, &fb, 8.0);
    assert!(ap.is_armed() && !ap.status().motors_on);
    // Armed with the motors off: the medium follows the arms, and the cause says so.
    let all: Vec<_> = got.iter().chain(texts(&out).iter()).cloned().collect();
    assert!(
        all.iter().any(|t| t == "Mode SURFACE -> AIR: motors off"),
        "{all:?}"
    );
    assert!(!all.iter().any(|t| t.ends_with(": disarmed")), "{all:?}");
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    assert!(
        !texts(&out).iter().any(|t| t.contains("retry")),
        "{:?}",
        texts(&out)
    );
}

// ---------------------------------------------------------------- robustness

#[test]
fn test_armed_hover_heartbeat_request_then_takeoff_in_one_datagram() {
    // From the autopilot fuzz target (fuzz/corpus/autopilot/regress-heartbeat-request-then-
    // takeoff): one datagram asks for a HEARTBEAT, then commands NAV_TAKEOFF (to 5 m). The HEARTBEAT says
    // Hold, as the vehicle was when it answered; the mode is then Takeoff, and the next step's
    // HEARTBEAT says so. The invariant checker held the datagram's HEARTBEAT to the state after
    // the whole datagram; it now checks a step's.
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    let mut watch = Watch::new(&ap);
    let request = gcs::command_long(MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(&[0.0]), 1, 1);
    let mut d = gcs.datagram(&request);
    let mut to_5m = NAN7;
    to_5m[6] = 5.0;
    d.extend(gcs.datagram(&gcs::command_long(MavCmd::MAV_CMD_NAV_TAKEOFF, to_5m, 1, 1)));
    ap.handle_datagram(ap.vehicle.now_us, 0, &d);
    let out = drain(&mut ap);
    let hb = last_heartbeat(&out);
    assert_eq!(
        FlightMode::from_custom_mode(hb.custom_mode),
        Some(FlightMode::Hold)
    );
    assert_eq!(ap.status().mode, FlightMode::Takeoff);
    watch.check(&ap, &out, None, "datagram");
    let t = ap.vehicle.now_us + STEP_US;
    let act = ap.step(t, &fb_at(HOVER, 0.0));
    let out = drain(&mut ap);
    let hb = last_heartbeat(&out);
    assert_eq!(
        FlightMode::from_custom_mode(hb.custom_mode),
        Some(FlightMode::Takeoff)
    );
    watch.check(&ap, &out, Some(&act), "step");
}

#[test]
fn test_any_time_jumps_never_panic() {
    let mut ap = armed_hover();
    let fb = fb_at(HOVER, 0.0);
    for t in [u64::MAX - 5, 3, u64::MAX, 0, 1 << 40] {
        ap.step(t, &fb);
        ap.handle_datagram(
            t,
            0,
            &Gcs::new().datagram(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
            })),
        );
        drain(&mut ap);
    }
}

/// Parameters the random-input test sets (to edge values, refused or not).
const RANDOM_PARAMS: [Param; 6] = [
    Param::NAV_RTL_ALT,
    Param::NAV_ACC_RAD,
    Param::MIS_CEILING,
    Param::FS_LINK_ACT,
    Param::FS_OFFB_TIMEOUT,
    Param::NAV_CROSS_TRIES,
];

/// A command or message a ground station might send, drawn from `r`: the commands that change
/// mode, arming, targets and the mission, with parameters from a set of edge values; offboard
/// setpoints; GCS HEARTBEATs.
fn random_request(r: u64) -> MavMessage {
    const VALUES: [f32; 16] = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        0.0,
        1.0,
        -1.0,
        2.0,
        3.0,
        4.0,
        5.0,
        6.0,
        ARM_FORCE_MAGIC,
        0.5,
        1e9,
        -3.0,
        38.867,
    ];
    const COMMANDS: [MavCmd; 11] = [
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        MavCmd::MAV_CMD_DO_SET_MODE,
        MavCmd::MAV_CMD_NAV_TAKEOFF,
        MavCmd::MAV_CMD_NAV_LAND,
        MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
        MavCmd::MAV_CMD_MISSION_START,
        MavCmd::MAV_CMD_DO_PAUSE_CONTINUE,
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavCmd::MAV_CMD_DO_CHANGE_SPEED,
        MavCmd::MAV_CMD_DO_SET_HOME,
        MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT,
    ];
    let v = |k: u32| VALUES[((r >> (4 * k + 8)) % VALUES.len() as u64) as usize];
    match r % 9 {
        0 => gcs::heartbeat(),
        8 => {
            let p = RANDOM_PARAMS[((r >> 40) % RANDOM_PARAMS.len() as u64) as usize];
            let kind = p.def().kind;
            let mut id = [0u8; 16];
            id[..p.name().len()].copy_from_slice(p.name().as_bytes());
            MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_value: param_protocol::encode_value(kind, v(0)),
                target_system: 1,
                target_component: 1,
                param_id: id.into(),
                param_type: param_protocol::mav_type(kind),
            })
        }
        1 => local_setpoint([v(0) % 8.0, v(1) % 8.0, v(2) % 8.0]),
        2 => {
            // A PX4 mode: main 4 sub 2..6, or main 6.
            let (main, sub) = if r.is_multiple_of(3) {
                (6.0, 0.0)
            } else {
                (4.0, 2.0 + ((r >> 8) % 5) as f32)
            };
            gcs::command_long(MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, main, sub]), 1, 1)
        }
        _ => {
            let cmd = COMMANDS[((r >> 3) % COMMANDS.len() as u64) as usize];
            let mut p = [v(0), v(1), v(2), v(3), v(4), v(5), v(6)];
            if cmd == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM && r.is_multiple_of(3) {
                // Arm or disarm, forced half the time.
                p[0] = ((r >> 40) % 2) as f32;
                p[1] = if (r >> 41).is_multiple_of(2) {
                    ARM_FORCE_MAGIC
                } else {
                    0.0
                };
            }
            gcs::command_long(cmd, p, 1, 1)
        }
    }
}

/// Feedback the random-input test moves the vehicle to: hovering, higher up and away, deep
/// underwater (arms flipped), floating, in the layer, or tilted over.
fn random_feedback(r: u64) -> Feedback {
    let mut fb = match r % 6 {
        0 => fb_at(HOVER, 0.0),
        1 => fb_at([2.0, 1.0, 5.0], 0.0),
        2 => fb_at(DEEP, core::f32::consts::PI),
        3 => fb_at(FLOAT, 0.0),
        4 => fb_at([0.0, 0.0, 0.2], 0.0),
        _ => fb_at(HOVER, 0.0),
    };
    if r % 6 == 5 {
        fb.euler_rad = [1.4, 0.0, 0.0];
    }
    fb
}

#[test]
fn test_any_random_payloads_of_handled_messages_keep_the_invariants() {
    // Valid frames (CRC right) of every message the autopilot handles, with random payloads
    // (NaN/inf floats, out-of-range enums, random targets), mixed with random commands and
    // setpoints while the feedback jumps between air, water, surface and tilted. After every
    // datagram and step the invariants of `Watch::check` hold; at checkpoints a downloaded
    // mission is the one last accepted (and a known mission is uploaded again).
    let ids: [u32; 24] = [
        0, 4, 11, 20, 21, 22, 23, 39, 40, 41, 43, 44, 45, 47, 51, 73, 75, 76, 84, 86, 111, 37, 38,
        243,
    ];
    let known = [(38.86701, 121.53101, 3.0), (38.86702, 121.53101, -2.0)];
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    upload(&mut ap, &mut gcs, &known);
    let mut watch = Watch::new(&ap);
    let mut fb = fb_at(HOVER, 0.0);
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let mut accepted = 0;
    let mut downloads = 0;
    let mut seen = std::collections::BTreeSet::new();
    for i in 0..20_000u32 {
        let id = ids[(next() % ids.len() as u64) as usize];
        let len = (next() % 64) as usize;
        let mut payload = [0u8; 64];
        for b in payload.iter_mut().take(len) {
            *b = next() as u8;
        }
        // Half of them addressed to us so they reach the handlers.
        if i % 2 == 0 && len > 2 {
            for b in payload.iter_mut().take(len) {
                if *b == 42 {
                    *b = 1;
                }
            }
        }
        let h = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: i as u8,
        };
        let frame = wire::encode_raw(h, id, &payload[..len.max(1)], MavMessage::extra_crc(id));
        let before = ap.link_stats().frames_received;
        ap.handle_datagram(ap.vehicle.now_us, (i % 3) as u8, frame.raw_bytes());
        accepted += (ap.link_stats().frames_received - before) as usize;
        let out = drain(&mut ap);
        watch.check(&ap, &out, None, &std::format!("datagram {i} (id {id})"));
        if i % 4 == 0 {
            let msg = random_request(next());
            let now = ap.vehicle.now_us;
            gcs.send(&mut ap, now, &msg);
            let out = drain(&mut ap);
            watch.check(&ap, &out, None, &std::format!("request {i}: {msg:?}"));
        }
        if i % 300 == 0 {
            fb = random_feedback(next());
        }
        if i % 10 == 0 {
            let t = ap.vehicle.now_us + STEP_US;
            let act = ap.step(t, &fb);
            let out = drain(&mut ap);
            watch.check(&ap, &out, Some(&act), &std::format!("step after {i}"));
            let s = ap.status();
            seen.insert((s.mode.name(), s.armed, s.medium.name()));
        }
        if i % 4000 == 3999 {
            // Quiet for longer than any transfer's timeout, then download.
            for k in 0..1500 {
                let t = ap.vehicle.now_us + STEP_US;
                let act = ap.step(t, &fb);
                let out = drain(&mut ap);
                watch.check(
                    &ap,
                    &out,
                    Some(&act),
                    &std::format!("quiet step {k} after {i}"),
                );
            }
            assert_eq!(download(&mut ap, &mut gcs), watch.accepted, "after {i}");
            // The known mission again, within the default limits.
            for p in RANDOM_PARAMS {
                ap.set_param(p, p.default_value()).unwrap();
            }
            upload(&mut ap, &mut gcs, &known);
            watch.accepted = stored_bits(&ap);
            assert_eq!(download(&mut ap, &mut gcs), watch.accepted, "after {i}");
            downloads += 1;
        }
    }
    assert!(
        accepted > 1000,
        "only {accepted} frames reached the handlers"
    );
    assert_eq!(downloads, 5);
    // The walk went through many states (modes armed and disarmed, both sides of the surface).
    assert!(seen.len() > 15, "{seen:?}");
}

mod strict_numbers;

#[test]
fn test_init_in_place_equals_new() {
    // GIVEN the same boot configuration
    let boot = BootConfig::new(7, 38.867, 121.531, 1.5);
    // WHEN one autopilot is built in place (a flight controller's static slot) and one by `new`
    let mut slot = std::boxed::Box::new(core::mem::MaybeUninit::<Autopilot>::uninit());
    let a = Autopilot::init(&mut slot, boot);
    let mut b = Autopilot::new(boot);
    // THEN they fly and talk the same: the same commands and frames over a second of steps
    let mut fa = [0u8; 300];
    let mut fb_ = [0u8; 300];
    for k in 0..1000u64 {
        let t = k * 1000;
        let fb = crate::feedback::Feedback::at_rest();
        assert_eq!(a.step(t, &fb), b.step(t, &fb));
        loop {
            let (x, y) = (a.poll_transmit(&mut fa), b.poll_transmit(&mut fb_));
            assert_eq!(x, y);
            let Some(n) = x else { break };
            assert_eq!(fa[..n], fb_[..n]);
        }
    }
    assert_eq!(a.status(), b.status());
    let sizes = Autopilot::part_sizes();
    assert_eq!(sizes[0].1, core::mem::size_of::<Autopilot>());
}
