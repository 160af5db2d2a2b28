//! The state CSV of a `sitl run`: one row per logged step with the full plant state, the
//! firmware's commands and what it reports about itself. Numbers are written in Rust's shortest
//! round-trip form, so two runs that computed the same values produce byte-identical files.

use crate::plant::PlantState;
use firmware_core::feedback::Actuators;
use std::io::{self, BufWriter, Write};

/// What the firmware says about itself at a step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FirmwareView {
    /// Control efforts U1..U4 (thrust [N], roll, pitch, yaw moments [N m]).
    pub effort: Option<[f32; 4]>,
    /// Position setpoint ENU [m] and yaw [rad], if the firmware has one.
    pub setpoint: Option<([f32; 3], f32)>,
    /// Medium mode (Figure 5) name and number, as the scenario CSV's `mode`, `mode_num`.
    pub medium: Option<(&'static str, u8)>,
    /// Flight mode name (HOLD, MISSION, ...).
    pub flight_mode: Option<String>,
    /// Armed.
    pub armed: Option<bool>,
}

/// Column names. Those the scenario CSV (`sitl scenario`) also has carry its names, so one plot
/// script reads both.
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
    "mode",
    "mode_num",
    "flight_mode",
    "armed",
];

/// rad/s -> rpm.
const RAD_S_TO_RPM: f64 = 60.0 / std::f64::consts::TAU;

/// Writes the state CSV.
pub struct StateCsv<W: Write> {
    out: BufWriter<W>,
    rows: u64,
}

impl<W: Write> StateCsv<W> {
    /// Start a CSV on `out`, writing the header line.
    pub fn new(out: W) -> io::Result<Self> {
        let mut out = BufWriter::with_capacity(64 * 1024, out);
        writeln!(out, "{}", COLUMNS.join(","))?;
        Ok(Self { out, rows: 0 })
    }

    /// Column names, in order.
    pub fn columns() -> &'static [&'static str] {
        COLUMNS
    }

    /// One row: state at its time, the commands computed on it, the medium's ks, the firmware.
    pub fn write_row(
        &mut self,
        s: &PlantState,
        cmd: &Actuators,
        ks: f64,
        fw: &FirmwareView,
    ) -> io::Result<()> {
        let v = s.velocity_enu_m_s();
        let q = s.attitude.into_inner();
        let e = s.euler_rad();
        let mut f: Vec<String> = Vec::with_capacity(COLUMNS.len());
        let mut num = |x: f64| f.push(format!("{x}"));
        num(s.t_s);
        s.position_enu_m.iter().for_each(|&x| num(x));
        v.iter().for_each(|&x| num(x));
        s.velocity_body_m_s.iter().for_each(|&x| num(x));
        [q.w, q.i, q.j, q.k].into_iter().for_each(&mut num);
        e.into_iter().for_each(&mut num);
        s.rates_body_rad_s.iter().for_each(|&x| num(x));
        s.rotor_omega_rad_s.into_iter().for_each(&mut num);
        s.rotor_omega_rad_s
            .into_iter()
            .for_each(|o| num(o * RAD_S_TO_RPM));
        num(s.arm_angle_rad);
        num(ks);
        cmd.rotor_omega_cmd_rad_s
            .into_iter()
            .for_each(|o| num(f64::from(o)));
        num(f64::from(cmd.arm_angle_cmd_rad));
        let opt = |x: Option<f32>| x.map(|v| format!("{v}")).unwrap_or_default();
        for i in 0..4 {
            f.push(opt(fw.effort.map(|u| u[i])));
        }
        for i in 0..3 {
            f.push(opt(fw.setpoint.map(|(p, _)| p[i])));
        }
        f.push(opt(fw.setpoint.map(|(_, yaw)| yaw)));
        f.push(fw.medium.map(|(n, _)| n.to_string()).unwrap_or_default());
        f.push(fw.medium.map(|(_, k)| k.to_string()).unwrap_or_default());
        f.push(fw.flight_mode.clone().unwrap_or_default());
        f.push(
            fw.armed
                .map(|a| u8::from(a).to_string())
                .unwrap_or_default(),
        );
        writeln!(self.out, "{}", f.join(","))?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Push buffered rows to the sink.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Flush and return the sink.
    pub fn into_inner(self) -> io::Result<W> {
        self.out.into_inner().map_err(|e| e.into_error())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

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
        csv.write_row(&s, &Actuators::idle(0.0), 0.6, &fw).unwrap();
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
    }
}
