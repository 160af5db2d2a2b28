//! The state CSV, one writer for both closed-loop runners: `sitl run` (`<stamp>.csv`) and
//! `sitl scenario` (`NAME.csv`), so one plot script reads both. Rows are streamed: one per logged
//! step with the full plant state, the commands computed on it and what the firmware reports
//! about itself. Numbers are written in Rust's shortest round-trip form, so two runs that computed
//! the same values produce byte-identical files.
//!
//! A field is empty when the firmware has no such value at that step (no setpoint yet); the
//! reference path `ideal_*` is `nan` in a run that flies no scenario (`sitl run`).

use crate::plant::{PlantState, SeaReport};
use firmware_core::feedback::Actuators;
use std::io::{self, BufWriter, Write};

/// What the firmware says about itself at a step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FirmwareView {
    /// Control efforts U1..U4 (thrust [N], roll, pitch, yaw moments [N m]).
    pub effort: Option<[f32; 4]>,
    /// The setpoint handed to the flight controller (navigator or scenario): position ENU [m]
    /// and commanded yaw [rad], if there is one (`sp_x_m` .. `sp_z_m`, `sp_yaw_rad`).
    pub setpoint: Option<([f32; 3], f32)>,
    /// Position target after the controller's shaping for the medium mode, ENU [m] (`tgt_*`).
    pub target_enu_m: Option<[f32; 3]>,
    /// The attitude controller's setpoint: roll, pitch, yaw [rad] (`att_sp_*`).
    pub attitude_sp_rad: Option<[f32; 3]>,
    /// Medium mode (Figure 5) name and number (`mode`, `mode_num`).
    pub medium: Option<(&'static str, u8)>,
    /// Flight mode name (HOLD, MISSION, ...).
    pub flight_mode: Option<String>,
    /// Armed.
    pub armed: Option<bool>,
}

/// Column names, in order.
const COLUMNS: &[&str] = &[
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "u_body_m_s",
    "v_body_m_s",
    "w_body_m_s",
    "qw",
    "qx",
    "qy",
    "qz",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "p_rad_s",
    "q_rad_s",
    "r_rad_s",
    "w1_rad_s",
    "w2_rad_s",
    "w3_rad_s",
    "w4_rad_s",
    "w1_rpm",
    "w2_rpm",
    "w3_rpm",
    "w4_rpm",
    "arm_rad",
    "ks",
    "cmd_w1_rad_s",
    "cmd_w2_rad_s",
    "cmd_w3_rad_s",
    "cmd_w4_rad_s",
    "arm_cmd_rad",
    "u1_n",
    "u2_n_m",
    "u3_n_m",
    "u4_n_m",
    "sp_x_m",
    "sp_y_m",
    "sp_z_m",
    "sp_yaw_rad",
    "ideal_x_m",
    "ideal_y_m",
    "ideal_z_m",
    "tgt_x_m",
    "tgt_y_m",
    "tgt_z_m",
    "att_sp_roll_rad",
    "att_sp_pitch_rad",
    "att_sp_yaw_rad",
    "mode",
    "mode_num",
    "flight_mode",
    "armed",
];

/// Rotor speed in rpm: Omega 60 / (2 pi).
pub fn rpm(omega_rad_s: f64) -> f64 {
    omega_rad_s * (60.0 / std::f64::consts::TAU)
}

/// The sea's columns (`shared/spec/waves.md` section 4), after all the others, in a run with a
/// sea or the elements model; `kr*` in elements mode only.
const SEA_COLUMNS: &[&str] = &["eta_m", "clear_m", "ks_v"];
const ROTOR_SHARE_COLUMNS: &[&str] = &["kr1", "kr2", "kr3", "kr4"];

/// The medium's columns of a row: ks (eq. 20) and, in a sea or with elements, the sea at the
/// vehicle (`Plant::medium_columns`). A bare ks converts into it (no sea columns).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MediumColumns {
    /// `ks`.
    pub ks: f64,
    /// `eta_m`, `clear_m`, `ks_v`, `kr1`..`kr4`.
    pub sea: Option<SeaReport>,
}

impl From<f64> for MediumColumns {
    fn from(ks: f64) -> Self {
        MediumColumns { ks, sea: None }
    }
}

/// Writes the state CSV.
pub struct StateCsv<W: Write> {
    out: BufWriter<W>,
    rows: u64,
    /// The header waits for the first row, which says whether there is a sea.
    header: bool,
}

impl<W: Write> StateCsv<W> {
    /// Start a CSV on `out`; the header line goes out with the first row (or on flush).
    pub fn new(out: W) -> io::Result<Self> {
        let out = BufWriter::with_capacity(64 * 1024, out);
        Ok(Self {
            out,
            rows: 0,
            header: false,
        })
    }

    fn write_header(&mut self, sea: Option<&SeaReport>) -> io::Result<()> {
        if self.header {
            return Ok(());
        }
        self.header = true;
        write!(self.out, "{}", COLUMNS.join(","))?;
        if let Some(r) = sea {
            write!(self.out, ",{}", SEA_COLUMNS.join(","))?;
            if r.kr.is_some() {
                write!(self.out, ",{}", ROTOR_SHARE_COLUMNS.join(","))?;
            }
        }
        writeln!(self.out)
    }

    /// Column names, in order.
    pub fn columns() -> &'static [&'static str] {
        COLUMNS
    }

    /// One row: state at its time, the commands computed on it, the medium's ks (eq. (20)), the
    /// firmware, and the scenario's reference (ideal) position [m] if the run flies one.
    pub fn write_row(
        &mut self,
        s: &PlantState,
        cmd: &Actuators,
        medium: impl Into<MediumColumns>,
        fw: &FirmwareView,
        ideal_enu_m: Option<[f64; 3]>,
    ) -> io::Result<()> {
        let MediumColumns { ks, sea } = medium.into();
        self.write_header(sea.as_ref())?;
        let v = s.velocity_enu_m_s();
        let q = s.attitude.into_inner();
        let e = s.euler_rad();
        let o = &mut self.out;
        write!(o, "{}", s.t_s)?;
        let nums = s
            .position_enu_m
            .iter()
            .chain(v.iter())
            .chain(s.velocity_body_m_s.iter())
            .copied()
            .chain([q.w, q.i, q.j, q.k])
            .chain(e)
            .chain(s.rates_body_rad_s.iter().copied())
            .chain(s.rotor_omega_rad_s)
            .chain(s.rotor_omega_rad_s.map(rpm))
            .chain([s.arm_angle_rad, ks])
            .chain(cmd.rotor_omega_cmd_rad_s.map(f64::from))
            .chain([f64::from(cmd.arm_angle_cmd_rad)]);
        for x in nums {
            write!(o, ",{x}")?;
        }
        fn opt<W: Write, const N: usize>(o: &mut W, x: Option<[f32; N]>) -> io::Result<()> {
            match x {
                Some(a) => a.iter().try_for_each(|v| write!(o, ",{v}")),
                None => (0..N).try_for_each(|_| write!(o, ",")),
            }
        }
        opt(o, fw.effort)?;
        opt(o, fw.setpoint.map(|(p, yaw)| [p[0], p[1], p[2], yaw]))?;
        for x in ideal_enu_m.unwrap_or([f64::NAN; 3]) {
            write!(o, ",{x}")?;
        }
        opt(o, fw.target_enu_m)?;
        opt(o, fw.attitude_sp_rad)?;
        match fw.medium {
            Some((name, num)) => write!(o, ",{name},{num}")?,
            None => write!(o, ",,")?,
        }
        write!(o, ",{}", fw.flight_mode.as_deref().unwrap_or_default())?;
        match fw.armed {
            Some(a) => write!(o, ",{}", u8::from(a))?,
            None => write!(o, ",")?,
        }
        if let Some(r) = sea {
            write!(o, ",{},{},{}", r.eta_m, r.clear_m, r.ks_v)?;
            if let Some(kr) = r.kr {
                write!(o, ",{},{},{},{}", kr[0], kr[1], kr[2], kr[3])?;
            }
        }
        writeln!(o)?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Push buffered rows to the sink.
    pub fn flush(&mut self) -> io::Result<()> {
        self.write_header(None)?;
        self.out.flush()
    }

    /// Flush and return the sink.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.write_header(None)?;
        self.out.into_inner().map_err(|e| e.into_error())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn test_rpm_conversion() {
        assert!((rpm(std::f64::consts::TAU) - 60.0).abs() < 1e-12);
        assert!((rpm(890.117_918_517_108) - 8500.0).abs() < 1e-6);
    }

    #[test]
    fn test_rows_have_every_column_and_rpm() {
        let mut s = PlantState::at_rest(Vector3::new(1.0, 2.0, -0.05), [0.0, 0.0, 0.5]);
        s.rotor_omega_rad_s = [std::f64::consts::TAU * 100.0 / 60.0; 4];
        let mut csv = StateCsv::new(Vec::new()).unwrap();
        let fw = FirmwareView {
            effort: Some([11.0, 0.0, 0.0, 0.0]),
            medium: Some(("AIR", 0)),
            flight_mode: Some("HOLD".into()),
            armed: Some(false),
            ..FirmwareView::default()
        };
        csv.write_row(&s, &Actuators::idle(0.0), 0.6, &fw, None)
            .unwrap();
        assert_eq!(csv.rows(), 1);
        let text = String::from_utf8(csv.into_inner().unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        let header: Vec<&str> = lines[0].split(',').collect();
        let row: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(header.len(), row.len());
        let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
        assert_eq!(col("x_m"), "1");
        assert_eq!(col("mode"), "AIR");
        assert_eq!(col("mode_num"), "0");
        assert_eq!(col("z_m"), "-0.05");
        assert!((col("w3_rpm").parse::<f64>().unwrap() - 100.0).abs() < 1e-9);
        assert_eq!(col("u1_n"), "11");
        assert_eq!(col("sp_x_m"), "");
        assert_eq!(col("flight_mode"), "HOLD");
        assert_eq!(col("armed"), "0");
        assert!((col("yaw_rad").parse::<f64>().unwrap() - 0.5).abs() < 1e-12);
        assert!(col("ideal_x_m").parse::<f64>().unwrap().is_nan());
        assert_eq!(col("tgt_z_m"), "");
    }

    #[test]
    fn test_scenario_fields_land_in_their_columns() {
        let s = PlantState::at_rest(Vector3::zeros(), [0.0; 3]);
        let mut csv = StateCsv::new(Vec::new()).unwrap();
        let fw = FirmwareView {
            setpoint: Some(([1.0, 2.0, 3.0], 0.25)),
            target_enu_m: Some([4.0, 5.0, 6.0]),
            attitude_sp_rad: Some([0.5, -0.5, 0.125]),
            ..FirmwareView::default()
        };
        let cmd = Actuators {
            rotor_omega_cmd_rad_s: [10.0, 20.0, 30.0, 40.0],
            arm_angle_cmd_rad: 1.5,
        };
        csv.write_row(&s, &cmd, 1.0, &fw, Some([7.0, 8.0, 9.0]))
            .unwrap();
        let text = String::from_utf8(csv.into_inner().unwrap()).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header, COLUMNS);
        let row: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(row.len(), COLUMNS.len());
        let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
        let cols = |names: &[&str]| names.iter().map(|n| col(n)).collect::<Vec<_>>().join(" ");
        assert_eq!(
            cols(&["sp_x_m", "sp_y_m", "sp_z_m", "sp_yaw_rad"]),
            "1 2 3 0.25"
        );
        assert_eq!(cols(&["ideal_x_m", "ideal_y_m", "ideal_z_m"]), "7 8 9");
        assert_eq!(cols(&["tgt_x_m", "tgt_y_m", "tgt_z_m"]), "4 5 6");
        assert_eq!(
            cols(&["att_sp_roll_rad", "att_sp_pitch_rad", "att_sp_yaw_rad"]),
            "0.5 -0.5 0.125"
        );
        assert_eq!(
            cols(&["cmd_w1_rad_s", "cmd_w4_rad_s", "arm_cmd_rad"]),
            "10 40 1.5"
        );
        assert_eq!(cols(&["u1_n", "mode", "flight_mode", "armed"]), "   ");
    }
}
