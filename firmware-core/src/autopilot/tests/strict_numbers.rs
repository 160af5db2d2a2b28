//! Issue 11 item 3, table-driven: every supported command ([`SUPPORTED`]) x each special value
//! (NaN, +Inf, -Inf, 1e38, -1e38, 0, -0, a denormal) in each parameter it reads, sent as
//! COMMAND_LONG and (for parameters other than the integer x/y) as COMMAND_INT. Each case checks
//! the ACK's result, the STATUSTEXT (a WARNING saying why for every refusal), and the state:
//! what ACCEPTED says was done, or nothing at all when refused.

use super::*;
use crate::autopilot::commands::SUPPORTED;
use crate::autopilot::flight_mode::FlightMode;
use crate::frames::yaw_ned_to_enu;
use crate::link::streams::{id, MIN_INTERVAL_US};
use crate::mission::validate::{MAX_ITEM_SPEED_M_S, MIN_SPEED_M_S, MIN_TAKEOFF_ALT_M};
use mavlink::{Message, MessageData};
use std::format;
use std::string::String;

const NAN: f32 = f32::NAN;
/// The values of the issue, in the order of every row's `expect` letters.
const SPECIAL: [f32; 8] = crate::number::SPECIAL_VALUES;

/// A location ~1.1 m north of home (f32 degrees, as COMMAND_LONG carries them).
const NEAR_LAT: f32 = 38.86701;
const NEAR_LON: f32 = 121.531;

/// Where a case starts.
#[derive(Clone, Copy, Debug)]
enum Start {
    /// Disarmed, floating at home.
    Disarmed,
    /// Armed, floating at home, motors off.
    ArmedSurface,
    /// Armed, hovering 2.5 m up in Hold.
    Hover,
    /// Hovering, a 3-waypoint mission stored, in Hold.
    HoverWithMission,
    /// Hovering, flying that mission.
    InMission,
}

fn start(s: Start) -> Autopilot {
    match s {
        Start::Disarmed => disarmed_on_surface(),
        Start::ArmedSurface => armed_on_surface(),
        Start::Hover => armed_hover(),
        Start::HoverWithMission | Start::InMission => {
            let mut ap = armed_hover();
            let mut gcs = Gcs::new();
            let (lat, lon) = (boot().home_lat_deg, boot().home_lon_deg);
            upload(
                &mut ap,
                &mut gcs,
                &[
                    (lat, lon, 2.5),
                    (lat + 1e-5, lon, 2.5),
                    (lat + 2e-5, lon, 2.5),
                ],
            );
            if matches!(s, Start::InMission) {
                let out = gcs.command(&mut ap, MavCmd::MAV_CMD_MISSION_START, p7(&[0.0]));
                assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
                assert_eq!(ap.modes.mode(), FlightMode::Mission);
            }
            ap
        }
    }
}

/// One command, one parameter slot (0: a command that reads none), a base parameter set and
/// what each special value in that slot must give: A accepted, D denied, U unsupported.
struct Row {
    cmd: MavCmd,
    start: Start,
    base: [f32; 7],
    slot: usize,
    expect: &'static str,
}

const fn row(cmd: MavCmd, start: Start, base: [f32; 7], slot: usize, expect: &'static str) -> Row {
    Row {
        cmd,
        start,
        base,
        slot,
        expect,
    }
}

const fn p(a: [f32; 7]) -> [f32; 7] {
    a
}

use MavCmd as C;
use Start as S;

/// The table. Letters follow [`SPECIAL`]: NaN, +Inf, -Inf, 1e38, -1e38, 0, -0, denormal.
#[rustfmt::skip]
const ROWS: &[Row] = &[
    // p1 arm: 0 (disarming the disarmed: nothing to do) or 1; p2 force: any finite number.
    row(C::MAV_CMD_COMPONENT_ARM_DISARM, S::Disarmed, p([1.0, NAN, NAN, NAN, NAN, NAN, NAN]), 1, "DDDDDAAD"),
    row(C::MAV_CMD_COMPONENT_ARM_DISARM, S::Disarmed, p([1.0, NAN, NAN, NAN, NAN, NAN, NAN]), 2, "ADDAAAAA"),
    // LAND (4/6): p1 base-mode flags (NaN or a byte), p2 main, p3 sub (NaN: 0, and 4/0 is none).
    row(C::MAV_CMD_DO_SET_MODE, S::Hover, p([1.0, 4.0, 6.0, NAN, NAN, NAN, NAN]), 1, "ADDDDAAD"),
    row(C::MAV_CMD_DO_SET_MODE, S::Hover, p([1.0, 4.0, 6.0, NAN, NAN, NAN, NAN]), 2, "DDDDDDDD"),
    row(C::MAV_CMD_DO_SET_MODE, S::Hover, p([1.0, 4.0, 6.0, NAN, NAN, NAN, NAN]), 3, "DDDDDDDD"),
    // p1 standard mode (LAND is 7): no special value names one of ours (FAILED, as the standard asks).
    row(C::MAV_CMD_DO_SET_STANDARD_MODE, S::Hover, p([7.0, NAN, NAN, NAN, NAN, NAN, NAN]), 1, "FDDFFFFF"),
    // No landing sequence in the mission: LAND where the vehicle is.
    row(C::MAV_CMD_DO_LAND_START, S::HoverWithMission, p([NAN; 7]), 0, "A"),
    // p7 altitude: NaN is NAV_TKO_ALT; 0, -0 and the denormal are below the 0.5 m minimum.
    row(C::MAV_CMD_NAV_TAKEOFF, S::ArmedSurface, p([NAN; 7]), 7, "ADDDDDDD"),
    // p5/p6 where: both NaN is here; one alone is ambiguous; 0 is a real, far place.
    row(C::MAV_CMD_NAV_LAND, S::Hover, p([NAN, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 5, "DDDDDDDD"),
    row(C::MAV_CMD_NAV_LAND, S::Hover, p([NAN, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 6, "DDDDDDDD"),
    row(C::MAV_CMD_NAV_LAND, S::Hover, p([NAN; 7]), 5, "ADDDDDDD"),
    row(C::MAV_CMD_NAV_RETURN_TO_LAUNCH, S::Hover, p([NAN; 7]), 0, "A"),
    // p1 first item: NaN the current one, else a whole item number.
    row(C::MAV_CMD_MISSION_START, S::HoverWithMission, p([NAN; 7]), 1, "ADDDDAAD"),
    // p1 item (NaN: keep), p2 reset 0/1 (NaN: no).
    row(C::MAV_CMD_DO_SET_MISSION_CURRENT, S::HoverWithMission, p([1.0, NAN, NAN, NAN, NAN, NAN, NAN]), 1, "ADDDDAAD"),
    row(C::MAV_CMD_DO_SET_MISSION_CURRENT, S::HoverWithMission, p([1.0, NAN, NAN, NAN, NAN, NAN, NAN]), 2, "ADDDDAAD"),
    // p1 0 pause, 1 continue; nothing else.
    row(C::MAV_CMD_DO_PAUSE_CONTINUE, S::InMission, p([0.0, NAN, NAN, NAN, NAN, NAN, NAN]), 1, "DDDDDAAD"),
    // ATTITUDE at 5 Hz: p1 message id (0, HEARTBEAT, is no stream), p2 interval (0 default,
    // the denormal clamped to 100 Hz and said, 1e38 longer than MESSAGE_INTERVAL can say).
    row(C::MAV_CMD_SET_MESSAGE_INTERVAL, S::Disarmed, p([30.0, 200_000.0, NAN, NAN, NAN, NAN, NAN]), 1, "DDDDDUUD"),
    row(C::MAV_CMD_SET_MESSAGE_INTERVAL, S::Disarmed, p([30.0, 200_000.0, NAN, NAN, NAN, NAN, NAN]), 2, "DDDDDAAA"),
    row(C::MAV_CMD_GET_MESSAGE_INTERVAL, S::Disarmed, p([30.0, NAN, NAN, NAN, NAN, NAN, NAN]), 1, "DDDDDAAD"),
    row(C::MAV_CMD_REQUEST_MESSAGE, S::Disarmed, p([30.0, NAN, NAN, NAN, NAN, NAN, NAN]), 1, "DDDDDAAD"),
    row(C::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, S::Disarmed, p([1.0, NAN, NAN, NAN, NAN, NAN, NAN]), 0, "A"),
    row(C::MAV_CMD_GET_HOME_POSITION, S::Disarmed, p([NAN; 7]), 0, "A"),
    // p1 1 here, 0 / NaN the location of p5/p6.
    row(C::MAV_CMD_DO_SET_HOME, S::Hover, p([0.0, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 1, "ADDDDAAD"),
    row(C::MAV_CMD_DO_SET_HOME, S::Hover, p([0.0, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 5, "DDDDDDDD"),
    row(C::MAV_CMD_DO_SET_HOME, S::Hover, p([0.0, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 6, "DDDDDDDD"),
    // p1 speed (below 0 and 0: default; tiny and huge: not flyable), p4 yaw (NaN keep; within a
    // turn), p5/p6 where (required), p7 altitude AMSL (NaN: keep; 0 the surface).
    row(C::MAV_CMD_DO_REPOSITION, S::Hover, p([NAN, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 1, "ADDDAAAD"),
    row(C::MAV_CMD_DO_REPOSITION, S::Hover, p([NAN, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 4, "ADDDDAAA"),
    row(C::MAV_CMD_DO_REPOSITION, S::Hover, p([NAN, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 5, "DDDDDDDD"),
    row(C::MAV_CMD_DO_REPOSITION, S::Hover, p([NAN, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 6, "DDDDDDDD"),
    row(C::MAV_CMD_DO_REPOSITION, S::Hover, p([NAN, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN]), 7, "ADDDDAAA"),
    // p1 type 0/1 (NaN: 1), p2 speed (NaN: no change; 0 and tiny not flyable).
    row(C::MAV_CMD_DO_CHANGE_SPEED, S::Hover, p([1.0, 2.0, NAN, NAN, NAN, NAN, NAN]), 1, "ADDDDAAD"),
    row(C::MAV_CMD_DO_CHANGE_SPEED, S::Hover, p([1.0, 2.0, NAN, NAN, NAN, NAN, NAN]), 2, "ADDDDDDD"),
    // p1 1 enable, 0 (and -0) disable; nothing else (ArduPilot's 2 is denied too).
    row(C::MAV_CMD_DO_FENCE_ENABLE, S::Hover, p([1.0, NAN, NAN, NAN, NAN, NAN, NAN]), 1, "DDDDDAAD"),
    // Motor 1 off: p1 unit (0 is no unit simulated), p2 type (0 OK), p3 instance (NaN, 0: all).
    row(C::MAV_CMD_INJECT_FAILURE, S::Disarmed, p([101.0, 1.0, 1.0, NAN, NAN, NAN, NAN]), 1, "DDDDDUUD"),
    row(C::MAV_CMD_INJECT_FAILURE, S::Disarmed, p([101.0, 1.0, 1.0, NAN, NAN, NAN, NAN]), 2, "DDDDDAAD"),
    row(C::MAV_CMD_INJECT_FAILURE, S::Disarmed, p([101.0, 1.0, 1.0, NAN, NAN, NAN, NAN]), 3, "ADDDDAAD"),
    // Gyro (p1 1); NaN and 0 in a slot: not this calibration (none at all is refused).
    row(C::MAV_CMD_PREFLIGHT_CALIBRATION, S::Disarmed, p([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 1, "DDDDDDDD"),
    row(C::MAV_CMD_PREFLIGHT_CALIBRATION, S::Disarmed, p([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 2, "ADDDDAAD"),
    row(C::MAV_CMD_PREFLIGHT_CALIBRATION, S::Disarmed, p([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 3, "ADDDDAAD"),
    row(C::MAV_CMD_PREFLIGHT_CALIBRATION, S::Disarmed, p([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 4, "ADDDDAAD"),
    row(C::MAV_CMD_PREFLIGHT_CALIBRATION, S::Disarmed, p([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 5, "ADDDDAAD"),
    row(C::MAV_CMD_PREFLIGHT_CALIBRATION, S::Disarmed, p([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 6, "ADDDDAAD"),
    row(C::MAV_CMD_PREFLIGHT_CALIBRATION, S::Disarmed, p([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 7, "ADDDDAAD"),
];

/// Everything a command may change: the modes, guidance (task, home, speed override, takeoff
/// altitude), parameters, telemetry schedule, offboard timing, the mission's position.
fn snapshot(ap: &Autopilot) -> String {
    let ex = ap.mission.service().executor();
    format!(
        "{:?}\n{:?}\n{:?}\n{:?}\n{:?}\n{} {:?}",
        ap.modes,
        ap.guidance,
        ap.settings.store(),
        ap.telemetry,
        ap.offboard,
        ex.current_seq(),
        ex.state()
    )
}

/// How a case was sent.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Via {
    Long,
    Int,
}

/// A parameter set as the message carries it: COMMAND_INT's x/y are 1e-7 degrees (NaN:
/// INT32_MAX, "not set"), frame GLOBAL_INT (AMSL; home is at 0 m AMSL here, so the same as
/// relative).
fn message(cmd: MavCmd, params: [f32; 7], via: Via) -> MavMessage {
    match via {
        Via::Long => gcs::command_long(cmd, params, 1, 1),
        Via::Int => {
            let e7 = |v: f32| {
                if v.is_nan() {
                    i32::MAX
                } else {
                    libm::round(v as f64 * 1e7) as i32
                }
            };
            MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                param1: params[0],
                param2: params[1],
                param3: params[2],
                param4: params[3],
                x: e7(params[4]),
                y: e7(params[5]),
                z: params[6],
                command: cmd,
                target_system: 1,
                target_component: 1,
                frame: MavFrame::MAV_FRAME_GLOBAL_INT,
                ..Default::default()
            })
        }
    }
}

/// Latitude/longitude the vehicle reads from params 5/6 as sent.
fn sent_location(params: [f32; 7], via: Via) -> (f64, f64) {
    match via {
        Via::Long => (params[4] as f64, params[5] as f64),
        Via::Int => (
            libm::round(params[4] as f64 * 1e7) * 1e-7,
            libm::round(params[5] as f64 * 1e7) * 1e-7,
        ),
    }
}

fn near(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-3
}

/// What ACCEPTED says was done, checked on the state after the command.
fn carried_out(
    cmd: MavCmd,
    params: [f32; 7],
    via: Via,
    ap: &Autopilot,
    out: &[MavMessage],
) -> Result<(), String> {
    let [p1, p2, _p3, p4, p5, _p6, p7] = params;
    let check = |ok: bool, what: &str| if ok { Ok(()) } else { Err(String::from(what)) };
    let origin = ap.origin;
    let location_enu = || {
        let (lat, lon) = sent_location(params, via);
        let p = origin.to_local_enu(lat, lon, origin.alt_amsl_m);
        [p[0], p[1]]
    };
    let sent = |mid: u32| out.iter().any(|m| m.message_id() == mid);
    match cmd {
        C::MAV_CMD_COMPONENT_ARM_DISARM => check(ap.modes.armed() == (p1 == 1.0), "armed"),
        C::MAV_CMD_DO_SET_MODE | C::MAV_CMD_DO_SET_STANDARD_MODE | C::MAV_CMD_DO_LAND_START => {
            check(ap.modes.mode() == FlightMode::Land, "mode LAND")
        }
        C::MAV_CMD_NAV_TAKEOFF => {
            let want = if p7.is_nan() { 2.5 } else { p7 };
            let Task::Takeoff { altitude_m, .. } = ap.guidance.task() else {
                return Err(format!("no takeoff task: {:?}", ap.guidance.task()));
            };
            check(
                ap.modes.mode() == FlightMode::Takeoff && altitude_m == want,
                "takeoff to the altitude",
            )
        }
        C::MAV_CMD_NAV_LAND => {
            let want = if p5.is_nan() {
                [0.0, 0.0]
            } else {
                location_enu()
            };
            let Task::Land { xy, .. } = ap.guidance.task() else {
                return Err(format!("no land task: {:?}", ap.guidance.task()));
            };
            check(
                ap.modes.mode() == FlightMode::Land && near(xy[0], want[0]) && near(xy[1], want[1]),
                "landing there",
            )
        }
        C::MAV_CMD_NAV_RETURN_TO_LAUNCH => check(ap.modes.mode() == FlightMode::Rtl, "mode RTL"),
        C::MAV_CMD_MISSION_START => {
            let want = if p1.is_nan() { 0 } else { p1 as u16 };
            check(
                ap.modes.mode() == FlightMode::Mission
                    && ap.mission.service().executor().current_seq() == want,
                "flying the mission from the item",
            )
        }
        C::MAV_CMD_DO_SET_MISSION_CURRENT => {
            let want = if p1.is_nan() { 0 } else { p1 as u16 };
            check(
                ap.mission.service().executor().current_seq() == want,
                "current item",
            )
        }
        C::MAV_CMD_DO_PAUSE_CONTINUE => check(ap.modes.mode() == FlightMode::Hold, "paused"),
        C::MAV_CMD_SET_MESSAGE_INTERVAL => {
            let got = ap.telemetry.message_interval_us(id::ATTITUDE);
            let want = if p2 == 0.0 {
                100_000
            } else if p2 < MIN_INTERVAL_US as f32 {
                MIN_INTERVAL_US as i32
            } else {
                p2 as i32
            };
            let said = p2 == 0.0
                || p2 >= MIN_INTERVAL_US as f32
                || texts(out).iter().any(|t| t.contains("clamped to 10000 us"));
            check(got == want && said, "ATTITUDE interval (a clamp said)")
        }
        C::MAV_CMD_GET_MESSAGE_INTERVAL => check(
            out.iter()
                .any(|m| matches!(m, MavMessage::MESSAGE_INTERVAL(i) if i.message_id as f32 == p1)),
            "MESSAGE_INTERVAL of the id",
        ),
        C::MAV_CMD_REQUEST_MESSAGE => check(sent(p1 as u32), "the message"),
        C::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
            check(sent(AUTOPILOT_VERSION_DATA::ID), "AUTOPILOT_VERSION")
        }
        C::MAV_CMD_GET_HOME_POSITION => check(sent(HOME_POSITION_DATA::ID), "HOME_POSITION"),
        C::MAV_CMD_DO_SET_HOME => {
            let want = if p1 == 1.0 {
                [0.0, 0.0]
            } else {
                location_enu()
            };
            let home = ap.guidance.home_enu_m();
            check(
                near(home[0], want[0]) && near(home[1], want[1]) && sent(HOME_POSITION_DATA::ID),
                "home moved there",
            )
        }
        C::MAV_CMD_DO_REPOSITION => {
            let xy = location_enu();
            let z = if p7.is_nan() { HOVER[2] } else { p7 };
            let speed = (p1 > 0.0).then_some(p1);
            let yaw = if p4.is_nan() { 0.0 } else { yaw_ned_to_enu(p4) };
            let Task::Goto {
                target_enu_m,
                yaw_rad,
                speed_m_s,
            } = ap.guidance.task()
            else {
                return Err(format!("no goto task: {:?}", ap.guidance.task()));
            };
            check(
                ap.modes.mode() == FlightMode::Hold
                    && near(target_enu_m[0], xy[0])
                    && near(target_enu_m[1], xy[1])
                    && target_enu_m[2] == z
                    && speed_m_s == speed
                    && near(yaw_rad, yaw),
                "going there at the speed and yaw",
            )
        }
        C::MAV_CMD_DO_CHANGE_SPEED => {
            let want = (!p2.is_nan()).then_some(p2);
            check(ap.guidance.speed_override_m_s() == want, "speed override")
        }
        C::MAV_CMD_DO_FENCE_ENABLE => check(
            ap.settings.store().get(Param::FENCE_ENABLE) == p1,
            "FENCE_ENABLE set to p1",
        ),
        C::MAV_CMD_INJECT_FAILURE => {
            // Type OFF (1) is factor 0, OK (0) factor 1; instance NaN / 0 is every motor.
            let factor = if p2 == 1.0 { 0.0 } else { 1.0 };
            let motors: &[Param] = &[
                Param::SIM_MOT1_FACT,
                Param::SIM_MOT2_FACT,
                Param::SIM_MOT3_FACT,
                Param::SIM_MOT4_FACT,
            ];
            let which = if params[2].is_nan() || params[2] == 0.0 {
                motors
            } else {
                &motors[..1]
            };
            let store = ap.settings.store();
            check(
                which.iter().all(|m| store.get(*m) == factor),
                "motor thrust factors",
            )
        }
        C::MAV_CMD_PREFLIGHT_CALIBRATION => check(
            texts(out)
                .iter()
                .any(|t| t == "[cal] calibration done: gyro"),
            "[cal] calibration done: gyro",
        ),
        other => Err(format!("{other:?} has no check")),
    }
}

/// Send one case and check it; Err says what went wrong.
fn run_case(row: &Row, value: Option<f32>, expect: char, via: Via) -> Result<(), String> {
    let mut params = row.base;
    if let Some(v) = value {
        params[row.slot - 1] = v;
    }
    let mut ap = start(row.start);
    let before = snapshot(&ap);
    let out = Gcs::new().command_msg(&mut ap, &message(row.cmd, params, via));
    let got = acks(&out);
    let want = match expect {
        'A' => MavResult::MAV_RESULT_ACCEPTED,
        'D' => MavResult::MAV_RESULT_DENIED,
        'U' => MavResult::MAV_RESULT_UNSUPPORTED,
        'F' => MavResult::MAV_RESULT_FAILED,
        _ => return Err(format!("bad letter {expect}")),
    };
    if got != [(row.cmd, want)] {
        return Err(format!(
            "ack {got:?}, expected {want:?}; texts {:?}",
            texts(&out)
        ));
    }
    if want == MavResult::MAV_RESULT_ACCEPTED {
        return carried_out(row.cmd, params, via, &ap, &out)
            .map_err(|what| format!("ACCEPTED but not done: {what}; texts {:?}", texts(&out)));
    }
    let warnings: Vec<String> = out
        .iter()
        .filter_map(|m| match m {
            MavMessage::STATUSTEXT(t) if t.severity == MavSeverity::MAV_SEVERITY_WARNING => {
                Some(String::from(t.text.to_str().unwrap_or("")))
            }
            _ => None,
        })
        .collect();
    if warnings.is_empty() {
        return Err(String::from(
            "refused without a STATUSTEXT WARNING saying why",
        ));
    }
    if value.is_some_and(f32::is_infinite) && !warnings.iter().any(|t| t.contains("not a number")) {
        return Err(format!("Inf refused, but not as such: {warnings:?}"));
    }
    let after = snapshot(&ap);
    if after != before {
        return Err(format!(
            "refused, yet the state changed:\n{before}\n->\n{after}"
        ));
    }
    Ok(())
}

impl Gcs {
    /// Send any message now; every frame queued in answer.
    fn command_msg(&mut self, ap: &mut Autopilot, msg: &MavMessage) -> Vec<MavMessage> {
        let now = ap.vehicle.now_us;
        self.send(ap, now, msg);
        drain(ap)
    }
}

#[test]
fn test_every_supported_command_x_special_values_in_each_read_parameter() {
    let mut failures = Vec::new();
    let mut cases = 0;
    for row in ROWS {
        let values: Vec<Option<f32>> = if row.slot == 0 {
            std::vec![None]
        } else {
            SPECIAL.iter().map(|v| Some(*v)).collect()
        };
        assert_eq!(
            row.expect.len(),
            values.len(),
            "{:?} p{}",
            row.cmd,
            row.slot
        );
        for (v, e) in values.iter().zip(row.expect.chars()) {
            // COMMAND_INT carries params 5/6 as integers: no special floats there.
            let vias: &[Via] = if matches!(row.slot, 5 | 6) {
                &[Via::Long]
            } else {
                &[Via::Long, Via::Int]
            };
            for via in vias {
                cases += 1;
                if let Err(why) = run_case(row, *v, e, *via) {
                    failures.push(format!(
                        "{:?} {:?} p{} = {:?}: {why}",
                        row.cmd, via, row.slot, v
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {cases} cases:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn test_table_covers_every_supported_command_and_read_parameter() {
    for (cmd, slots) in SUPPORTED {
        let rows: Vec<&Row> = ROWS.iter().filter(|r| r.cmd == *cmd).collect();
        assert!(!rows.is_empty(), "{cmd:?} has no row");
        if slots.is_empty() {
            assert!(rows.iter().any(|r| r.slot == 0), "{cmd:?}");
        }
        for s in *slots {
            assert!(rows.iter().any(|r| r.slot == *s), "{cmd:?} p{s} has no row");
        }
        for r in &rows {
            assert!(
                r.slot == 0 || slots.contains(&r.slot),
                "{cmd:?} p{} is not read",
                r.slot
            );
        }
    }
}

#[test]
fn test_every_command_answered_other_than_unsupported_is_in_the_table() {
    // GIVEN every command id the dialect knows, all parameters NaN
    let mut payload = [0u8; COMMAND_LONG_DATA::ENCODED_LEN];
    for id in 0..=u16::MAX {
        payload[28..30].copy_from_slice(&id.to_le_bytes());
        let Ok(c) = COMMAND_LONG_DATA::deser(mavlink::MavlinkVersion::V2, &payload) else {
            continue;
        };
        let mut ap = disarmed_on_surface();
        let out = Gcs::new().command(&mut ap, c.command, [NAN; 7]);
        // THEN whatever is not UNSUPPORTED is a supported command of the table
        let known = SUPPORTED.iter().any(|(cmd, _)| *cmd == c.command);
        let answered = acks(&out)
            .iter()
            .any(|(_, r)| *r != MavResult::MAV_RESULT_UNSUPPORTED);
        assert!(
            !answered || known,
            "{:?} is handled but not in SUPPORTED",
            c.command
        );
    }
}

#[test]
fn test_unread_parameters_are_ignored_whatever_they_hold() {
    // GIVEN each row's base, accepted as it is
    for row in ROWS.iter().filter(|r| r.slot <= 1) {
        let slots = SUPPORTED.iter().find(|(c, _)| *c == row.cmd).unwrap().1;
        let mut ap = start(row.start);
        let base = acks(&Gcs::new().command(&mut ap, row.cmd, row.base));
        // WHEN every parameter it does not read holds +Inf or -1e38
        for junk in [f32::INFINITY, -1e38] {
            let mut params = row.base;
            for (i, v) in params.iter_mut().enumerate() {
                if !slots.contains(&(i + 1)) {
                    *v = junk;
                }
            }
            let mut ap = start(row.start);
            let got = acks(&Gcs::new().command(&mut ap, row.cmd, params));
            // THEN the answer is the same
            assert_eq!(got, base, "{:?} with {junk} in unread parameters", row.cmd);
        }
    }
}

#[test]
fn test_armed_hover_takeoff_below_the_vehicle_denied() {
    // GIVEN hovering at 2.5 m
    for alt in [1e-30, 1.0, 1.9] {
        let mut ap = armed_hover();
        let before = snapshot(&ap);
        // WHEN a takeoff to below it is asked for
        let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_NAV_TAKEOFF, [NAN; 7].with7(alt));
        // THEN it is refused, said, and nothing moves (no descent called "takeoff complete")
        assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED, "{alt}");
        assert_said(&out, |t| t.starts_with("Takeoff denied"));
        assert_eq!(snapshot(&ap), before);
    }
    // A takeoff to where it is or above is carried out.
    for alt in [2.5, 4.0] {
        let mut ap = armed_hover();
        let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_NAV_TAKEOFF, [NAN; 7].with7(alt));
        assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED, "{alt}");
        assert!(
            matches!(ap.guidance.task(), Task::Takeoff { altitude_m, .. } if altitude_m == alt)
        );
    }
}

#[test]
fn test_armed_hover_reposition_faster_than_the_vehicle_flies_denied() {
    // GIVEN hovering (LIM_VXY_A 3.5 m/s in air)
    let mut ap = armed_hover();
    let before = snapshot(&ap);
    // WHEN a reposition at 1e9 m/s arrives
    let params = [1e9, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN];
    let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_DO_REPOSITION, params);
    // THEN it is refused with the range, and nothing changes
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
    assert_said(&out, |t| t == "Reposition denied: 1e9 m/s not in 0.05..3.5");
    assert_eq!(snapshot(&ap), before);
    // At the limit it is flown at that speed.
    let out = Gcs::new().command(
        &mut ap,
        MavCmd::MAV_CMD_DO_REPOSITION,
        [3.5, NAN, NAN, NAN, NEAR_LAT, NEAR_LON, NAN],
    );
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert!(matches!(ap.guidance.task(), Task::Goto { speed_m_s: Some(s), .. } if s == 3.5));
}

#[test]
fn test_armed_hover_change_speed_above_the_water_limit_accepted_and_said() {
    // GIVEN hovering (LIM_VXY_A 3.5, LIM_VXY_W 0.6 m/s)
    let mut ap = armed_hover();
    // WHEN DO_CHANGE_SPEED asks for 2 m/s
    let out = Gcs::new().command(&mut ap, MavCmd::MAV_CMD_DO_CHANGE_SPEED, p7(&[1.0, 2.0]));
    // THEN it applies, and the vehicle says it cannot fly that under water
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(ap.guidance.speed_override_m_s(), Some(2.0));
    assert_said(&out, |t| {
        t == "Speed 2 m/s: at most 0.6 in the slower medium"
    });
}

#[test]
fn test_limits_are_the_parameter_tables() {
    // The mission's and commands' number limits are the table's, not a copy that drifts.
    assert_eq!(MIN_TAKEOFF_ALT_M, Param::NAV_TKO_ALT.def().min);
    assert_eq!(MIN_SPEED_M_S, Param::NAV_WATER_SPD.def().min);
    assert_eq!(MIN_SPEED_M_S, Param::LIM_VXY_W.def().min);
    assert_eq!(MAX_ITEM_SPEED_M_S, Param::LIM_VXY_A.def().max);
}

/// `[f32; 7]` with param 7 set.
trait With7 {
    fn with7(self, v: f32) -> Self;
}

impl With7 for [f32; 7] {
    fn with7(mut self, v: f32) -> Self {
        self[6] = v;
        self
    }
}

#[test]
fn test_armed_hover_offboard_velocity_1e38_clamped_and_said_once() {
    // GIVEN hovering in Offboard
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 6.0, 0.0]));
    let velocity_east = |vy: f32| {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            vy,
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            type_mask: PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Y_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Z_IGNORE
                | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })
    };
    // WHEN velocity setpoints of 1e38 m/s east stream in
    let mut out = Vec::new();
    for _ in 0..5 {
        out.extend(gcs.command_msg(&mut ap, &velocity_east(1e38)));
        out.extend(run(&mut ap, &fb_at(HOVER, 0.0), 0.5));
    }
    // THEN the reference moves east, up to LIM_VXY_A 3.5 m/s (not at 0: no overflow), said once
    let v = setpoint(&ap).velocity_enu_m_s;
    assert!((v[0] - 3.5).abs() < 1e-3 && v[1].abs() < 1e-6, "{v:?}");
    let said = texts(&out)
        .iter()
        .filter(|t| t.starts_with("Offboard: velocity clamped to 3.5/3.5/1.5 m/s"))
        .count();
    assert_eq!(said, 1);
    // WHEN one with an infinite field arrives: THEN refused, said, the task unchanged
    let task = ap.guidance.task();
    let out = gcs.command_msg(&mut ap, &velocity_east(f32::INFINITY));
    assert_said(&out, |t| t == "Offboard: velocity inf not a number");
    assert_eq!(ap.guidance.task(), task);
}

/// SET_ATTITUDE_TARGET as MAVSDK `set_attitude` sends it: roll/pitch/yaw (NED, deg), thrust.
fn attitude_target(roll_deg: f32, pitch_deg: f32, yaw_deg: f32, thrust: f32) -> MavMessage {
    let q = crate::frames::quaternion_from_euler([
        roll_deg.to_radians(),
        pitch_deg.to_radians(),
        yaw_deg.to_radians(),
    ]);
    MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        q,
        thrust,
        type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

#[test]
fn test_armed_hover_offboard_attitude_flown_in_air_refused_under_water() {
    // GIVEN hovering in Offboard
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 6.0, 0.0]));
    // WHEN roll 15 deg at 50 % thrust streams in for 0.5 s
    let mut out = Vec::new();
    for _ in 0..10 {
        out.extend(gcs.command_msg(&mut ap, &attitude_target(15.0, 0.0, 90.0, 0.5)));
        out.extend(run(&mut ap, &fb_at(HOVER, 0.0), 0.05));
    }
    // THEN the controller flies that roll (paper roll of a NED right roll), at that thrust,
    // still in Offboard, nothing refused
    let fc = ap.flight_controller();
    assert!(fc.flies_attitude());
    let roll = fc.status().attitude_sp_rad[0];
    assert!((roll.abs() - 15f32.to_radians()).abs() < 1e-3, "{roll}");
    assert!(fc.status().thrust_body_z_n > 0.0);
    assert_eq!(ap.flight_mode(), FlightMode::Offboard);
    assert!(texts(&out).is_empty(), "{:?}", texts(&out));
    // WHEN a roll beyond LIM_TILT_A (0.4 rad) arrives: THEN flown at the limit, said
    let out = gcs.command_msg(&mut ap, &attitude_target(40.0, 0.0, 90.0, 0.5));
    run(&mut ap, &fb_at(HOVER, 0.0), 0.02);
    assert_said(&out, |t| {
        t.starts_with("Offboard: attitude held within LIM_TILT_A")
    });
    let roll = ap.flight_controller().status().attitude_sp_rad[0];
    assert!((roll.abs() - 0.4).abs() < 1e-5, "{roll}");
    // WHEN a thrust outside 0..1 or a position setpoint arrives: THEN refused / back to the laws
    let out = gcs.command_msg(&mut ap, &attitude_target(0.0, 0.0, 0.0, 1.5));
    assert_said(&out, |t| t == "Offboard: thrust 1.5 outside 0..1");
    // AND under water: refused, with the reason, and the stream not fed
    let mut ap = armed_underwater();
    let mut gcs = Gcs::new();
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 6.0, 0.0]));
    let out = gcs.command_msg(&mut ap, &attitude_target(10.0, 0.0, 0.0, 0.5));
    assert_said(&out, |t| {
        t.starts_with("Offboard: attitude setpoints refused in WATER (air only")
    });
    run(&mut ap, &fb_at(DEEP, core::f32::consts::PI), 0.05);
    assert!(!ap.flight_controller().flies_attitude());
}
