//! `--speedup` changes only how long the loop sleeps, never what is computed: the real binary
//! flies the same mission over real UDP at two speedups (take off, a waypoint in air, one across
//! the surface 1.5 m down, land: surface and disarm), and the two state CSVs, aligned on the step
//! the vehicle armed, follow the same trajectory. The in-process test with scripted inputs at fixed
//! simulated times, byte for byte, is
//! `sim::runner::tests::test_pacing_does_not_change_what_is_computed`.
//!
//! Why aligned and within a tolerance rather than byte for byte: the client's datagrams arrive at
//! wall-clock times, so at another speedup they land on other simulated steps. The mission is
//! uploaded while the vehicle floats disarmed (nothing moves), and everything that starts the
//! flight (mode MISSION and arm) travels in one datagram, so both runs start flying on one step
//! each, from the same floating state, with the same mission. From there the flight is a function
//! of its inputs only; what can still differ is everything keyed to absolute simulated time
//! (the phase of the 10-step SIM_* refresh and of the telemetry schedule, the f64 clock's rounding)
//! and the ground station's heartbeats, which feed no control law (the one answer to them, the
//! link-loss failsafe, is timed by the wall clock the client lives in, so it fires at neither
//! speedup: the firmware times links by the host's link clock, not by simulated time). None of
//! that moves the vehicle: measured, the
//! aligned runs agree to the last bit. The tolerance, 1 um in position and 1 urad in attitude and
//! arm angle, only leaves room for rounding of the absolute clock, six orders of magnitude below a
//! flight of metres in which the arms turn through pi twice; a speedup that changed the
//! computation (a step scaled by it, a wall-clock dt, a dropped or doubled step, a command applied
//! late) shows up as millimetres to metres.

mod host_support;

use host_support::{command, start, Client, TIMEOUT};
use mavlink::dialects::common as mav;
use std::time::Duration;

/// Largest position difference between the aligned runs [m] (see the module comment).
const POSITION_TOL_M: f64 = 1e-6;
/// Largest attitude and arm angle difference [rad].
const ANGLE_TOL_RAD: f64 = 1e-6;

/// The mission, LOCAL_NED (x north, y east, z down from home on the surface) [m].
const TAKEOFF_UP_M: f32 = 2.0;
const AIR_WAYPOINT_NED_M: [f32; 3] = [2.0, 0.0, -2.0];
const WATER_WAYPOINT_NED_M: [f32; 3] = [4.0, 0.0, 1.5];

/// One run's state CSV.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn parse(text: &str) -> Table {
        let mut lines = text.lines();
        let header = lines
            .next()
            .expect("header")
            .split(',')
            .map(str::to_string)
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        Table { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }

    fn num(&self, row: usize, col: usize) -> f64 {
        self.rows[row][col].parse().unwrap()
    }

    /// The first row armed.
    fn armed_at(&self) -> usize {
        let armed = self.col("armed");
        self.rows
            .iter()
            .position(|r| r[armed] == "1")
            .expect("the vehicle never armed")
    }
}

fn item(seq: u16, command: mav::MavCmd, ned_m: [f32; 3]) -> mav::MavMessage {
    mav::MavMessage::MISSION_ITEM_INT(mav::MISSION_ITEM_INT_DATA {
        param4: f32::NAN,
        // MISSION_ITEM_INT carries local x, y as metres * 1e4.
        x: (ned_m[0] * 1e4).round() as i32,
        y: (ned_m[1] * 1e4).round() as i32,
        z: ned_m[2],
        seq,
        command,
        target_system: 1,
        target_component: 1,
        frame: mav::MavFrame::MAV_FRAME_LOCAL_NED,
        autocontinue: 1,
        ..Default::default()
    })
}

/// Upload the mission the vehicle pulls item by item (MISSION_COUNT -> MISSION_REQUEST_INT ->
/// MISSION_ITEM_INT ... -> MISSION_ACK), as a ground station does.
fn upload(client: &mut Client, to: std::net::SocketAddr) {
    use mav::MavCmd::*;
    let items = [
        item(0, MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, -TAKEOFF_UP_M]),
        item(1, MAV_CMD_NAV_WAYPOINT, AIR_WAYPOINT_NED_M),
        item(2, MAV_CMD_NAV_WAYPOINT, WATER_WAYPOINT_NED_M),
        // Up to the surface above the last waypoint (a local (0, 0) would be home).
        item(
            3,
            MAV_CMD_NAV_LAND,
            [WATER_WAYPOINT_NED_M[0], WATER_WAYPOINT_NED_M[1], 0.0],
        ),
    ];
    client.send(
        to,
        &mav::MavMessage::MISSION_COUNT(mav::MISSION_COUNT_DATA {
            count: items.len() as u16,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
    );
    loop {
        let (_, _, m) = client
            .wait_for(to, TIMEOUT, |_, h, m| {
                h.system_id == 1
                    && matches!(
                        m,
                        mav::MavMessage::MISSION_REQUEST_INT(_) | mav::MavMessage::MISSION_ACK(_)
                    )
            })
            .expect("the vehicle did not pull the mission");
        match m {
            mav::MavMessage::MISSION_REQUEST_INT(r) => {
                client.send(to, &items[usize::from(r.seq)]);
            }
            mav::MavMessage::MISSION_ACK(a) => {
                assert_eq!(
                    a.mavtype,
                    mav::MavMissionResult::MAV_MISSION_ACCEPTED,
                    "mission refused"
                );
                return;
            }
            _ => unreachable!(),
        }
    }
}

fn armed(m: &mav::MavMessage) -> Option<bool> {
    match m {
        mav::MavMessage::HEARTBEAT(hb) => Some(
            hb.base_mode
                .contains(mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
        ),
        _ => None,
    }
}

/// Fly the mission at `speedup`; the state CSV, a row every step.
fn fly(speedup: &str) -> Table {
    let dir = tempfile::tempdir().unwrap();
    let sitl = start(dir.path(), &["--speedup", speedup, "--csv-rate", "1000"]);
    let to = sitl.gcs;
    let mut client = Client::new();
    assert!(client.wait_heartbeat(to, 1).is_some());
    // The link-loss failsafe stays on (FS_LINK_ACT 2): the client's heartbeats every 0.5 s of
    // wall time keep the link at any speedup, inf included, because link loss is timed by the
    // wall clock (docs/sitl.md, "Time").
    upload(&mut client, to);
    // Mode MISSION (PX4 main 4, sub 4) and arm in one datagram: the flight starts on one step.
    let mut start_flight = host_support::encode(
        255,
        100,
        &command(
            mav::MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0],
        ),
    );
    start_flight.extend(host_support::encode(
        255,
        101,
        &command(
            mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
    ));
    client.send_raw(to, &start_flight);
    let flight = Duration::from_secs(300);
    client
        .wait_for(to, flight, |_, h, m| {
            h.system_id == 1 && armed(m) == Some(true)
        })
        .expect("the vehicle did not arm");
    // The mission ends with NAV_LAND: on the surface it disarms.
    client
        .wait_for(to, flight, |_, h, m| {
            h.system_id == 1 && armed(m) == Some(false)
        })
        .expect("the mission did not end disarmed");
    let csv = sitl.csv.clone();
    let done = sitl.stop("TERM");
    assert!(done.status.success(), "{done:#?}");
    Table::parse(&std::fs::read_to_string(csv).unwrap())
}

#[test]
fn test_speedup_flies_the_same_mission() {
    let slow = fly("4");
    let fast = fly("inf");
    let (a0, b0) = (slow.armed_at(), fast.armed_at());
    let n = (slow.rows.len() - a0).min(fast.rows.len() - b0);
    let [x, y, z] = ["x_m", "y_m", "z_m"].map(|c| slow.col(c));
    let angles = ["roll_rad", "pitch_rad", "yaw_rad", "arm_rad"].map(|c| slow.col(c));
    let (arm, armed, mode) = (slow.col("arm_rad"), slow.col("armed"), slow.col("mode"));
    assert_eq!(slow.header, fast.header);

    // What was compared is a flight that moved: up into the air, over, down into the water with
    // the arms flipped, back up to the surface, disarmed.
    let series = |c: usize| (0..n).map(|k| slow.num(a0 + k, c)).collect::<Vec<_>>();
    let up = series(z);
    let top = up.iter().cloned().fold(f64::MIN, f64::max);
    let bottom = up.iter().cloned().fold(f64::MAX, f64::min);
    let north = series(y).into_iter().fold(f64::MIN, f64::max);
    let arm_max = series(arm).into_iter().fold(f64::MIN, f64::max);
    assert!(top > 1.5, "never flew: highest {top} m");
    assert!(bottom < -1.0, "never dived: lowest {bottom} m");
    assert!(north > 3.5, "never went north: {north} m");
    assert!(arm_max > 3.0, "the arms never flipped: {arm_max} rad");
    assert_eq!(
        slow.rows[a0 + n - 1][armed],
        "0",
        "compared span ends armed"
    );

    let mut worst_pos = 0.0f64;
    let mut worst_angle = 0.0f64;
    for k in 0..n {
        let (i, j) = (a0 + k, b0 + k);
        for c in [x, y, z] {
            worst_pos = worst_pos.max((slow.num(i, c) - fast.num(j, c)).abs());
        }
        for c in angles {
            worst_angle = worst_angle.max((slow.num(i, c) - fast.num(j, c)).abs());
        }
        assert_eq!(
            slow.rows[i][mode], fast.rows[j][mode],
            "medium mode differs {k} steps after arming"
        );
        assert!(
            worst_pos <= POSITION_TOL_M && worst_angle <= ANGLE_TOL_RAD,
            "speedup changed the flight {k} steps after arming: position {worst_pos} m, \
             angles {worst_angle} rad apart"
        );
    }
    eprintln!(
        "{n} steps compared: worst position difference {worst_pos:e} m, angles {worst_angle:e} rad"
    );
}
