//! A state CSV ([`crate::sim::state_csv`]: `sitl run`, `sitl scenario`, `campaign --rerun`) read
//! back as the view's states, decimated to what a page plays smoothly.

use super::schema::State;
use anyhow::{bail, Context};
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
}
