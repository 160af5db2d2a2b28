//! A state CSV ([`crate::sim::state_csv`]: `sitl run`, `sitl scenario`, `campaign --rerun`) or a
//! tlog ([`crate::tlog`]: `sitl run`) read back as the view's states, decimated to what a page
//! plays smoothly.

use super::schema::{State, Text};
use anyhow::{bail, Context};
use firmware_core::frames;
use firmware_core::link::telemetry::OMEGA_MAX_RAD_S;
use firmware_core::modes::MediumMode;
use mavlink::dialects::common::{MavAutopilot, MavMessage, MavModeFlag, MavType};
use std::path::Path;

/// Frames sent to the page at most; longer files are decimated evenly (every mode change kept).
pub const MAX_FRAMES: usize = 20_000;

/// The file's states (decimated) and its row count.
pub fn read_state_csv(path: &Path) -> anyhow::Result<(Vec<State>, usize)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    parse_state_csv(&text).with_context(|| format!("{}: not a state CSV", path.display()))
}

/// [`read_state_csv`] of the text.
pub fn parse_state_csv(text: &str) -> anyhow::Result<(Vec<State>, usize)> {
    let mut lines = text.lines();
    let Some(header) = lines.next() else {
        bail!("empty file");
    };
    let header: Vec<&str> = header.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let need = |name: &str| col(name).with_context(|| format!("no column {name}"));
    let t = need("t_s")?;
    let pos = [need("x_m")?, need("y_m")?, need("z_m")?];
    let vel = [need("vx_m_s")?, need("vy_m_s")?, need("vz_m_s")?];
    let q = [need("qw")?, need("qx")?, need("qy")?, need("qz")?];
    let eul = [need("roll_rad")?, need("pitch_rad")?, need("yaw_rad")?];
    let w = [
        need("w1_rad_s")?,
        need("w2_rad_s")?,
        need("w3_rad_s")?,
        need("w4_rad_s")?,
    ];
    let wc = [
        col("cmd_w1_rad_s"),
        col("cmd_w2_rad_s"),
        col("cmd_w3_rad_s"),
        col("cmd_w4_rad_s"),
    ];
    let arm = need("arm_rad")?;
    let arm_cmd = col("arm_cmd_rad");
    let ks = need("ks")?;
    let sp = [col("sp_x_m"), col("sp_y_m"), col("sp_z_m")];
    let tgt = [col("tgt_x_m"), col("tgt_y_m"), col("tgt_z_m")];
    let (mode, mode_num) = (col("mode"), col("mode_num"));
    let (flight_mode, armed) = (col("flight_mode"), col("armed"));

    let rows: Vec<&str> = lines.filter(|l| !l.trim().is_empty()).collect();
    let stride = rows.len().div_ceil(MAX_FRAMES).max(1);
    let mut frames = Vec::with_capacity(rows.len().min(MAX_FRAMES + 64));
    let mut last_mode: Option<u8> = None;
    for (i, line) in rows.iter().enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let get = |c: usize| f.get(c).copied().unwrap_or("");
        let num = |c: usize| -> anyhow::Result<f64> {
            get(c)
                .parse::<f64>()
                .with_context(|| format!("row {}: {} = {:?}", i + 2, header[c], get(c)))
        };
        let opt = |c: Option<usize>| c.and_then(|c| get(c).parse::<f64>().ok());
        let opt3 = |c: [Option<usize>; 3]| -> Option<[f64; 3]> {
            Some([opt(c[0])?, opt(c[1])?, opt(c[2])?])
        };
        let medium_num = mode_num
            .and_then(|c| get(c).parse::<u8>().ok())
            .unwrap_or(0);
        let changed = last_mode != Some(medium_num);
        last_mode = Some(medium_num);
        if i % stride != 0 && !changed && i + 1 != rows.len() {
            continue;
        }
        frames.push(State {
            t_s: num(t)?,
            pos_m: [num(pos[0])?, num(pos[1])?, num(pos[2])?],
            vel_m_s: [num(vel[0])?, num(vel[1])?, num(vel[2])?],
            q: [num(q[0])?, num(q[1])?, num(q[2])?, num(q[3])?],
            euler_rad: [num(eul[0])?, num(eul[1])?, num(eul[2])?],
            omega_rad_s: [num(w[0])?, num(w[1])?, num(w[2])?, num(w[3])?],
            omega_cmd_rad_s: wc.map(|c| opt(c).unwrap_or(0.0)),
            arm_rad: num(arm)?,
            arm_cmd_rad: opt(arm_cmd).unwrap_or(0.0),
            ks: num(ks)?,
            medium: mode.map(|c| get(c).to_string()).unwrap_or_default(),
            medium_num,
            flight_mode: flight_mode
                .map(|c| get(c).to_string())
                .filter(|s| !s.is_empty()),
            armed: armed.and_then(|c| match get(c) {
                "1" => Some(true),
                "0" => Some(false),
                _ => None,
            }),
            setpoint_m: opt3(sp),
            target_m: opt3(tgt),
            link: None,
        });
    }
    if frames.is_empty() {
        bail!("no rows");
    }
    Ok((frames, rows.len()))
}

/// A recording read back: states (decimated), the vehicle's STATUSTEXTs, and the file's rows
/// (CSV rows, or the tlog's position messages).
#[derive(Debug, Default)]
pub struct Loaded {
    /// States in time order.
    pub frames: Vec<State>,
    /// STATUSTEXTs in time order (tlogs only).
    pub texts: Vec<Text>,
    /// Rows (positions) in the file.
    pub rows: usize,
}

/// A state CSV or a tlog (by its extension `.tlog`); `eps_m` is the transition layer's half
/// thickness, for the ks a tlog does not carry.
pub fn read_file(path: &Path, eps_m: f64) -> anyhow::Result<Loaded> {
    if path
        .extension()
        .is_some_and(|x| x.eq_ignore_ascii_case("tlog"))
    {
        let bytes =
            std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
        return parse_tlog(&bytes, eps_m)
            .with_context(|| format!("{}: not a usable tlog", path.display()));
    }
    let (frames, rows) = read_state_csv(path)?;
    Ok(Loaded {
        frames,
        texts: Vec::new(),
        rows,
    })
}

/// STATUSTEXTs kept from a tlog at most (the first ones).
pub const MAX_TEXTS: usize = 2_000;

/// The vehicle's telemetry in a tlog as the view's states: one state per LOCAL_POSITION_NED,
/// with the latest ATTITUDE, HEARTBEAT (flight mode, armed), SERVO_OUTPUT_RAW (commanded rotor
/// speeds and arm angle), ESC_STATUS (rotor speeds) and POSITION_TARGET_LOCAL_NED (when
/// streamed) before it. The Figure 5 mode is the flight controller's own STATUSTEXT line `Mode A
/// -> B: cause` (docs/mavlink.md, Telemetry), AIR until the first one. What telemetry does not
/// carry: the arm angle is the commanded one (SERVO_OUTPUT_RAW), ks is eq. (20) of the reported
/// height over a flat surface. NED/FRD to ENU/FLU here, once, with `firmware_core::frames`.
/// Only the vehicle's frames count (the first sender of a HEARTBEAT that is not a ground
/// station's); the ground stations' frames in the log are skipped.
pub fn parse_tlog(bytes: &[u8], eps_m: f64) -> anyhow::Result<Loaded> {
    let mut vehicle: Option<u8> = None;
    let mut boot_us: Option<u64> = None;
    let mut cur = State {
        q: [1.0, 0.0, 0.0, 0.0],
        medium: MediumMode::Air.name().to_string(),
        ..State::default()
    };
    let mut all = Vec::new();
    let mut texts = Vec::new();
    let mut records = 0usize;
    for rec in crate::tlog::records(bytes) {
        records += 1;
        let Some(Ok(f)) = firmware_core::link::wire::Frames::new(rec.frame).next() else {
            continue;
        };
        let Ok(msg) = f.parse() else {
            continue;
        };
        if vehicle.is_none() {
            if let MavMessage::HEARTBEAT(h) = &msg {
                if h.mavtype != MavType::MAV_TYPE_GCS
                    && h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
                {
                    vehicle = Some(f.sysid);
                }
            }
        }
        if vehicle != Some(f.sysid) || f.compid != 1 {
            continue;
        }
        let t_s = |boot: Option<u64>| {
            boot.map_or(0.0, |b| rec.unix_time_us.saturating_sub(b) as f64 * 1e-6)
        };
        match msg {
            MavMessage::HEARTBEAT(h) => {
                cur.armed = Some(
                    h.base_mode
                        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                );
                cur.flight_mode =
                    firmware_core::autopilot::flight_mode::FlightMode::from_custom_mode(
                        h.custom_mode,
                    )
                    .map(|m| m.name().to_string());
            }
            MavMessage::ATTITUDE(a) => {
                let e = frames::euler_ned_frd_to_enu_flu([a.roll, a.pitch, a.yaw]);
                cur.euler_rad = e.map(f64::from);
                cur.q = frames::quaternion_from_euler(e).map(f64::from);
            }
            MavMessage::SERVO_OUTPUT_RAW(s) => {
                let frac = |pwm: u16| (f64::from(pwm) - 1000.0).clamp(0.0, 1000.0) / 1000.0;
                cur.omega_cmd_rad_s = [s.servo1_raw, s.servo2_raw, s.servo3_raw, s.servo4_raw]
                    .map(|p| frac(p) * f64::from(OMEGA_MAX_RAD_S));
                cur.arm_cmd_rad = frac(s.servo5_raw) * std::f64::consts::PI;
                cur.arm_rad = cur.arm_cmd_rad;
            }
            MavMessage::ESC_STATUS(e) => {
                cur.omega_rad_s = e
                    .rpm
                    .map(|r| f64::from(r) * 2.0 * std::f64::consts::PI / 60.0);
            }
            MavMessage::POSITION_TARGET_LOCAL_NED(p) => {
                let t = frames::ned_to_enu([p.x, p.y, p.z]);
                cur.setpoint_m = Some(t.map(f64::from));
            }
            MavMessage::STATUSTEXT(s) => {
                let text = s.text.to_str().unwrap_or("").to_string();
                if let Some(m) = medium_of_mode_line(&text) {
                    cur.medium = m.name().to_string();
                    cur.medium_num = m.number();
                }
                if texts.len() < MAX_TEXTS {
                    texts.push(Text {
                        t_s: t_s(boot_us),
                        severity: s.severity as u8,
                        text,
                    });
                }
            }
            MavMessage::LOCAL_POSITION_NED(p) => {
                // Simulated time from the message's own clock; the stamps share it (boot time +
                // simulated time), so texts go on the same axis (those before the first
                // position, at boot, at 0).
                let b = *boot_us.get_or_insert(
                    rec.unix_time_us
                        .saturating_sub(u64::from(p.time_boot_ms) * 1000),
                );
                cur.t_s = t_s(Some(b));
                cur.pos_m = frames::ned_to_enu([p.x, p.y, p.z]).map(f64::from);
                cur.vel_m_s = frames::ned_to_enu([p.vx, p.vy, p.vz]).map(f64::from);
                cur.ks = crate::plant::medium::ks(cur.pos_m[2], eps_m);
                all.push(cur.clone());
            }
            _ => {}
        }
    }
    if records == 0 {
        bail!("no tlog records (8-byte stamp + MAVLink frame)");
    }
    if all.is_empty() {
        bail!("no LOCAL_POSITION_NED of a vehicle in {records} records");
    }
    let rows = all.len();
    Ok(Loaded {
        frames: decimate(all),
        texts,
        rows,
    })
}

/// The Figure 5 mode a flight controller line `Mode A -> B: cause` enters.
fn medium_of_mode_line(text: &str) -> Option<MediumMode> {
    let rest = text.strip_prefix("Mode ")?;
    let (_, to) = rest.split_once(" -> ")?;
    let to = to.split(':').next()?.trim();
    MediumMode::ALL.into_iter().find(|m| m.name() == to)
}

/// At most [`MAX_FRAMES`], evenly, keeping every mode change and the last state.
fn decimate(all: Vec<State>) -> Vec<State> {
    let stride = all.len().div_ceil(MAX_FRAMES).max(1);
    if stride == 1 {
        return all;
    }
    let n = all.len();
    let mut last_mode = None;
    let mut out = Vec::with_capacity(MAX_FRAMES + 64);
    for (i, s) in all.into_iter().enumerate() {
        let changed = last_mode != Some(s.medium_num);
        last_mode = Some(s.medium_num);
        if i % stride == 0 || changed || i + 1 == n {
            out.push(s);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PlantState;
    use crate::sim::state_csv::{FirmwareView, StateCsv};
    use firmware_core::feedback::Actuators;
    use nalgebra::Vector3;

    #[test]
    fn test_a_written_csv_reads_back_as_states() {
        let mut csv = StateCsv::new(Vec::new()).unwrap();
        for i in 0..3 {
            let s = PlantState::at_rest(Vector3::new(1.0, 2.0, -0.5 * i as f64), [0.0; 3]);
            let fw = FirmwareView {
                medium: Some(if i < 2 { ("AIR", 0) } else { ("WATER", 4) }),
                flight_mode: Some("HOLD".into()),
                armed: Some(true),
                ..FirmwareView::default()
            };
            csv.write_row(&s, &Actuators::idle(3.0), 0.5, &fw, None)
                .unwrap();
        }
        let text = String::from_utf8(csv.into_inner().unwrap()).unwrap();
        let (frames, rows) = parse_state_csv(&text).unwrap();
        assert_eq!((frames.len(), rows), (3, 3));
        assert_eq!(frames[2].pos_m, [1.0, 2.0, -1.0]);
        assert_eq!(frames[2].medium, "WATER");
        assert_eq!(frames[2].medium_num, 4);
        assert_eq!(frames[0].flight_mode.as_deref(), Some("HOLD"));
        assert_eq!(frames[0].armed, Some(true));
        assert_eq!(frames[0].arm_cmd_rad, 3.0);
        assert_eq!(frames[0].setpoint_m, None);
        assert!(parse_state_csv("a,b\n1,2\n").is_err());
        assert!(parse_state_csv("").is_err());
    }

    #[test]
    fn test_long_files_are_decimated_keeping_mode_changes() {
        let mut csv = StateCsv::new(Vec::new()).unwrap();
        let n = MAX_FRAMES * 3 + 7;
        for i in 0..n {
            let mut s = PlantState::at_rest(Vector3::zeros(), [0.0; 3]);
            s.t_s = i as f64;
            let fw = FirmwareView {
                medium: Some(if i == 1001 { ("WATER", 4) } else { ("AIR", 0) }),
                ..FirmwareView::default()
            };
            csv.write_row(&s, &Actuators::idle(0.0), 0.0, &fw, None)
                .unwrap();
        }
        let text = String::from_utf8(csv.into_inner().unwrap()).unwrap();
        let (frames, rows) = parse_state_csv(&text).unwrap();
        assert_eq!(rows, n);
        assert!(frames.len() <= MAX_FRAMES + 4, "{}", frames.len());
        assert!(frames.iter().any(|f| f.t_s == 1001.0 && f.medium_num == 4));
        assert_eq!(frames.last().unwrap().t_s, (n - 1) as f64);
    }

    #[test]
    fn test_mode_lines_and_unusable_tlogs() {
        assert_eq!(
            medium_of_mode_line("Mode ENTRY_DIVE -> WATER: below layer"),
            Some(MediumMode::Water)
        );
        assert_eq!(medium_of_mode_line("Mode HOLD: by command"), None);
        assert_eq!(medium_of_mode_line("Mode A -> NOPE: x"), None);
        assert!(parse_tlog(b"", 0.25).is_err());
        assert!(parse_tlog(b"t_s,x_m\n1,2\n", 0.25).is_err());
        // A ground station's heartbeat alone: no vehicle, no positions.
        let mut w = crate::tlog::TlogWriter::new(Vec::new());
        let hb =
            firmware_core::link::wire::gcs::frame(0, &firmware_core::link::wire::gcs::heartbeat());
        w.write_frame(1, hb.raw_bytes()).unwrap();
        let err = parse_tlog(&w.into_inner().unwrap(), 0.25).unwrap_err();
        assert!(err.to_string().contains("LOCAL_POSITION_NED"), "{err}");
    }
}
