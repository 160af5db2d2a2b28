//! The numbers of a run that `docs/reproduction.md` compares with the paper: step response,
//! peaks, steady values, water entry and exit, per-leg overshoot and tracking; `summary.txt`.

use std::fmt::Write as _;

use firmware_core::flight::MediumMode;

use super::file::Scenario;
use super::record::Sample;
use super::trajectory::{dist3, Leg, Trajectory};
use crate::sim::state_csv::rpm;

/// The numbers `docs/reproduction.md` compares with the paper.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Step scenarios: first time within the tolerance of the target [s].
    pub time_to_target_s: Option<f64>,
    /// Step scenarios: time after which it stays within the tolerance [s].
    pub settled_s: Option<f64>,
    /// Step scenarios: distance to the target at the end [m].
    pub final_error_m: Option<f64>,
    /// Step scenarios: largest travel past the target along the start->target line, % of its length.
    pub overshoot_pct: Option<f64>,
    /// Step scenarios: largest per-axis overshoot, % of that axis' step.
    pub axis_overshoot_pct: Option<f64>,
    /// Largest |roll| [rad].
    pub peak_roll_rad: f64,
    /// Largest |pitch| [rad].
    pub peak_pitch_rad: f64,
    /// Largest |yaw| [rad].
    pub peak_yaw_rad: f64,
    /// Largest U1 [N].
    pub u1_peak_n: f64,
    /// Mean U1 over the last second [N].
    pub u1_steady_n: f64,
    /// Largest rotor speed [rad/s].
    pub omega_peak_rad_s: f64,
    /// Mean rotor speed over the last second [rad/s].
    pub omega_steady_rad_s: f64,
    /// First time fully in the water (h < -eps) [s].
    pub water_entry_s: Option<f64>,
    /// First time fully out of the water (h > eps) after having been in it [s].
    pub water_exit_s: Option<f64>,
    /// Largest arm angle reached [rad].
    pub arm_max_rad: f64,
    /// Largest horizontal distance from the point where the vehicle entered the layer, over all
    /// stays inside the layer after the first exit from it [m].
    pub layer_drift_m: f64,
    /// Mode changes as (t [s], mode).
    pub modes: Vec<(f64, MediumMode)>,
    /// Largest tilt of the body z axis from the vertical, acos(cos(roll) cos(pitch)) [rad].
    pub peak_tilt_rad: f64,
    /// Legs scenarios: one entry per leg.
    pub legs: Vec<LegSummary>,
}

/// How one leg of a [`Trajectory::Legs`] path was flown, over its window from the leg's start to
/// the next leg's start (the end of the run for the last one).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LegSummary {
    /// Start waypoint [m].
    pub from_enu_m: [f64; 3],
    /// End waypoint [m].
    pub to_enu_m: [f64; 3],
    /// When the target left `from` [s].
    pub start_s: f64,
    /// When the moving target arrived at `to` [s].
    pub arrive_s: f64,
    /// Largest travel past `to` along the leg's direction [m].
    pub overshoot_m: f64,
    /// Largest distance from the leg's straight line (perpendicular to it) [m].
    pub cross_track_m: f64,
    /// Largest distance from the moving target (the ideal point; with `moving = false` the point
    /// the moving target would be at) while it moved [m].
    pub lag_m: f64,
    /// Time after which the vehicle stays within the tolerance of `to` in the window [s]; None if
    /// it is outside at the window's end.
    pub settled_s: Option<f64>,
    /// Distance to `to` at the window's end [m].
    pub final_error_m: f64,
    /// Largest tilt in the window [rad].
    pub peak_tilt_rad: f64,
    /// Largest horizontal speed in the window [m/s].
    pub peak_speed_xy_m_s: f64,
}

/// Tilt of the body z axis from the vertical [rad].
pub fn tilt_rad(euler_rad: [f64; 3]) -> f64 {
    (euler_rad[0].cos() * euler_rad[1].cos())
        .clamp(-1.0, 1.0)
        .acos()
}

impl LegSummary {
    /// Compute for `leg` from the samples in its window [start, end) (`end` = infinity for the last).
    pub fn compute(leg: &Leg, samples: &[Sample], end_s: f64, tolerance_m: f64) -> LegSummary {
        let (a, b) = (leg.from_enu_m, leg.to_enu_m);
        let len = leg.length_m();
        let u: [f64; 3] = if len > 1e-9 {
            std::array::from_fn(|i| (b[i] - a[i]) / len)
        } else {
            [0.0; 3]
        };
        let mut s = LegSummary {
            from_enu_m: a,
            to_enu_m: b,
            start_s: leg.start_s,
            arrive_s: leg.arrive_s,
            ..LegSummary::default()
        };
        let window: Vec<&Sample> = samples
            .iter()
            .filter(|x| x.t_s >= leg.start_s && x.t_s < end_s)
            .collect();
        for x in &window {
            let p = x.position_enu_m;
            let r: [f64; 3] = std::array::from_fn(|i| p[i] - b[i]);
            let along = r[0] * u[0] + r[1] * u[1] + r[2] * u[2];
            s.overshoot_m = s.overshoot_m.max(along);
            let perp = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2] - along * along)
                .max(0.0)
                .sqrt();
            s.cross_track_m = s.cross_track_m.max(perp);
            if x.t_s < leg.arrive_s && !leg.crossing {
                s.lag_m = s.lag_m.max(dist3(p, x.ideal_enu_m));
            }
            s.peak_tilt_rad = s.peak_tilt_rad.max(tilt_rad(x.euler_rad));
            let v = x.velocity_enu_m_s;
            s.peak_speed_xy_m_s = s.peak_speed_xy_m_s.max((v[0] * v[0] + v[1] * v[1]).sqrt());
            s.final_error_m = dist3(p, b);
        }
        let last_out = window
            .iter()
            .rposition(|x| dist3(x.position_enu_m, b) > tolerance_m);
        s.settled_s = match last_out {
            None => window.first().map(|x| x.t_s),
            Some(i) => window.get(i + 1).map(|x| x.t_s),
        };
        s
    }
}

impl Summary {
    /// Compute from the samples.
    pub fn compute(
        sc: &Scenario,
        samples: &[Sample],
        start: [f64; 3],
        _weight_n: f64,
        eps: f64,
    ) -> Summary {
        let mut s = Summary::default();
        let Some(last) = samples.last() else {
            return s;
        };
        for x in samples {
            s.peak_roll_rad = s.peak_roll_rad.max(x.euler_rad[0].abs());
            s.peak_pitch_rad = s.peak_pitch_rad.max(x.euler_rad[1].abs());
            s.peak_yaw_rad = s.peak_yaw_rad.max(x.euler_rad[2].abs());
            s.u1_peak_n = s.u1_peak_n.max(x.effort[0]);
            s.omega_peak_rad_s = x
                .rotor_omega_rad_s
                .iter()
                .fold(s.omega_peak_rad_s, |a, w| a.max(*w));
            s.arm_max_rad = s.arm_max_rad.max(x.arm_angle_rad);
            s.peak_tilt_rad = s.peak_tilt_rad.max(tilt_rad(x.euler_rad));
        }
        if let Trajectory::Legs { tolerance_m, .. } = sc.trajectory {
            let legs = sc.trajectory.legs();
            s.legs = legs
                .iter()
                .enumerate()
                .map(|(i, leg)| {
                    let end = legs.get(i + 1).map_or(f64::INFINITY, |n| n.start_s);
                    LegSummary::compute(leg, samples, end, tolerance_m)
                })
                .collect();
        }
        let tail: Vec<&Sample> = samples.iter().filter(|x| x.t_s >= last.t_s - 1.0).collect();
        let n = tail.len().max(1) as f64;
        s.u1_steady_n = tail.iter().map(|x| x.effort[0]).sum::<f64>() / n;
        s.omega_steady_rad_s = tail
            .iter()
            .map(|x| x.rotor_omega_rad_s.iter().sum::<f64>() / 4.0)
            .sum::<f64>()
            / n;

        let mut been_in_water = false;
        let mut left_layer = false;
        let mut layer_entry: Option<[f64; 2]> = None;
        let mut prev_mode = None;
        for x in samples {
            let h = x.position_enu_m[2];
            if h < -eps && s.water_entry_s.is_none() {
                s.water_entry_s = Some(x.t_s);
            }
            been_in_water |= h < -eps;
            if been_in_water && h > eps && s.water_exit_s.is_none() {
                s.water_exit_s = Some(x.t_s);
            }
            if h.abs() > eps {
                left_layer = true;
                layer_entry = None;
            } else if left_layer {
                let p = [x.position_enu_m[0], x.position_enu_m[1]];
                let e = *layer_entry.get_or_insert(p);
                s.layer_drift_m = s
                    .layer_drift_m
                    .max(((p[0] - e[0]).powi(2) + (p[1] - e[1]).powi(2)).sqrt());
            }
            if prev_mode != Some(x.mode) {
                s.modes.push((x.t_s, x.mode));
                prev_mode = Some(x.mode);
            }
        }

        if let Trajectory::Step {
            target_enu_m: t,
            tolerance_m,
            ..
        } = sc.trajectory
        {
            let dist = |p: &[f64; 3]| {
                ((p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2) + (p[2] - t[2]).powi(2)).sqrt()
            };
            s.time_to_target_s = samples
                .iter()
                .find(|x| dist(&x.position_enu_m) <= tolerance_m)
                .map(|x| x.t_s);
            let last_out = samples
                .iter()
                .rposition(|x| dist(&x.position_enu_m) > tolerance_m);
            s.settled_s = match last_out {
                None => Some(samples[0].t_s),
                Some(i) if i + 1 < samples.len() => Some(samples[i + 1].t_s),
                Some(_) => None,
            };
            s.final_error_m = Some(dist(&last.position_enu_m));
            let d = [t[0] - start[0], t[1] - start[1], t[2] - start[2]];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if len > 1e-9 {
                let along = samples
                    .iter()
                    .map(|x| {
                        let p = x.position_enu_m;
                        ((p[0] - start[0]) * d[0]
                            + (p[1] - start[1]) * d[1]
                            + (p[2] - start[2]) * d[2])
                            / len
                    })
                    .fold(f64::MIN, f64::max);
                s.overshoot_pct = Some(((along - len) / len * 100.0).max(0.0));
                let mut axis = 0.0f64;
                for i in 0..3 {
                    if d[i].abs() > 1e-9 {
                        let m = samples
                            .iter()
                            .map(|x| (x.position_enu_m[i] - t[i]) * d[i].signum())
                            .fold(f64::MIN, f64::max);
                        axis = axis.max(m / d[i].abs() * 100.0);
                    }
                }
                s.axis_overshoot_pct = Some(axis.max(0.0));
            }
        }
        s
    }

    /// Human-readable summary (also written to summary.txt).
    pub fn text(&self, weight_n: f64) -> String {
        let mut o = String::new();
        let opt =
            |v: Option<f64>, unit: &str| v.map_or("-".to_string(), |v| format!("{v:.3} {unit}"));
        let _ = writeln!(o, "time_to_target      {}", opt(self.time_to_target_s, "s"));
        let _ = writeln!(o, "settled             {}", opt(self.settled_s, "s"));
        let _ = writeln!(o, "final_error         {}", opt(self.final_error_m, "m"));
        let _ = writeln!(o, "overshoot_line      {}", opt(self.overshoot_pct, "%"));
        let _ = writeln!(
            o,
            "overshoot_axis      {}",
            opt(self.axis_overshoot_pct, "%")
        );
        let _ = writeln!(
            o,
            "peak_roll           {:.4} rad ({:.2} deg)",
            self.peak_roll_rad,
            self.peak_roll_rad.to_degrees()
        );
        let _ = writeln!(
            o,
            "peak_pitch          {:.4} rad ({:.2} deg)",
            self.peak_pitch_rad,
            self.peak_pitch_rad.to_degrees()
        );
        let _ = writeln!(o, "peak_yaw            {:.4} rad", self.peak_yaw_rad);
        let _ = writeln!(
            o,
            "peak_tilt           {:.4} rad ({:.2} deg)",
            self.peak_tilt_rad,
            self.peak_tilt_rad.to_degrees()
        );
        let _ = writeln!(o, "u1_peak             {:.3} N", self.u1_peak_n);
        let _ = writeln!(
            o,
            "u1_steady           {:.4} N (m g = {:.4} N, {:+.3} %)",
            self.u1_steady_n,
            weight_n,
            (self.u1_steady_n / weight_n - 1.0) * 100.0
        );
        let _ = writeln!(
            o,
            "omega_peak          {:.1} rad/s ({:.0} rpm)",
            self.omega_peak_rad_s,
            rpm(self.omega_peak_rad_s)
        );
        let _ = writeln!(
            o,
            "omega_steady        {:.1} rad/s ({:.0} rpm)",
            self.omega_steady_rad_s,
            rpm(self.omega_steady_rad_s)
        );
        let _ = writeln!(o, "water_entry         {}", opt(self.water_entry_s, "s"));
        let _ = writeln!(o, "water_exit          {}", opt(self.water_exit_s, "s"));
        let _ = writeln!(o, "arm_max             {:.4} rad", self.arm_max_rad);
        let _ = writeln!(o, "layer_drift         {:.4} m", self.layer_drift_m);
        let modes: Vec<String> = self
            .modes
            .iter()
            .map(|(t, m)| format!("{t:.3} {m}"))
            .collect();
        let _ = writeln!(o, "modes               {}", modes.join(", "));
        for (i, l) in self.legs.iter().enumerate() {
            let f = |p: [f64; 3]| format!("({:.1}, {:.1}, {:.1})", p[0], p[1], p[2]);
            let _ = writeln!(
                o,
                "leg {i}               {} -> {} t {:.1}-{:.1} s: overshoot {:.3} m, cross-track {:.3} m, \
lag {:.3} m, settled {}, final {:.3} m, tilt {:.3} rad, vxy {:.2} m/s",
                f(l.from_enu_m),
                f(l.to_enu_m),
                l.start_s,
                l.arrive_s,
                l.overshoot_m,
                l.cross_track_m,
                l.lag_m,
                opt(l.settled_s, "s"),
                l.final_error_m,
                l.peak_tilt_rad,
                l.peak_speed_xy_m_s
            );
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leg_summary_measures_overshoot_cross_track_and_settling() {
        // 20 m at 0.5 m/s from t = 0, then 5 s dwell (the next leg starts at 45 s)
        let leg = Leg {
            from_enu_m: [0.0, 0.0, -3.0],
            to_enu_m: [20.0, 0.0, -3.0],
            start_s: 0.0,
            arrive_s: 40.0,
            end_s: 45.0,
            crossing: false,
        };
        let at = |t: f64, x: f64, y: f64| Sample {
            t_s: t,
            mode: MediumMode::Water,
            position_enu_m: [x, y, -3.0],
            velocity_enu_m_s: [0.0; 3],
            euler_rad: [0.0, 0.1, 0.0],
            rates_body_rad_s: [0.0; 3],
            setpoint_enu_m: [0.0; 3],
            ideal_enu_m: [x, 0.0, -3.0],
            target_enu_m: [0.0; 3],
            attitude_sp_rad: [0.0; 3],
            effort: [0.0; 4],
            rotor_omega_rad_s: [0.0; 4],
            arm_angle_rad: 0.0,
            arm_cmd_rad: 0.0,
            ks: 1.0,
        };
        let samples = [
            at(0.0, 0.0, 0.0),
            at(20.0, 10.0, 0.2),
            at(40.0, 20.4, 0.0),
            at(41.0, 20.2, 0.0),
            at(42.0, 20.1, 0.0),
            at(50.0, 30.0, 0.0), // next leg's window: ignored
        ];
        let s = LegSummary::compute(&leg, &samples, 45.0, 0.3);
        assert!((s.overshoot_m - 0.4).abs() < 1e-9, "{s:?}");
        assert!((s.cross_track_m - 0.2).abs() < 1e-9);
        assert_eq!(s.settled_s, Some(41.0));
        assert!((s.final_error_m - 0.1).abs() < 1e-9);
        assert!((s.peak_tilt_rad - 0.1).abs() < 1e-9);
    }
}
