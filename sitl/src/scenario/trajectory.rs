//! The host-side setpoint generator: a scenario's trajectory (step, sine, waypoint legs), what the
//! mission layer would send the flight controller at each instant, and the ideal (base) path the
//! summary and the plots compare against.

use anyhow::bail;
use firmware_core::flight::Setpoint;
use serde::Deserialize;

/// The setpoint the mission layer would send, as a function of time.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Trajectory {
    /// A fixed position target; the ideal path is the straight line from the start to it.
    Step {
        /// Target [m], ENU.
        target_enu_m: [f64; 3],
        /// Target yaw [rad].
        #[serde(default)]
        yaw_rad: f64,
        /// Where "at the target" starts, for the summary [m].
        #[serde(default = "default_tolerance")]
        tolerance_m: f64,
    },
    /// Per axis a sin(w t + phase) + offset; z adds `surface_offset_m` sign(z) (Section 5.3):
    /// sign of the vehicle's altitude outside the layer, of the base trajectory inside it.
    Sine {
        /// a [m].
        amplitude_m: [f64; 3],
        /// w [rad/s].
        omega_rad_s: [f64; 3],
        /// phase [rad].
        #[serde(default)]
        phase_rad: [f64; 3],
        /// offset [m].
        #[serde(default)]
        offset_m: [f64; 3],
        /// The paper's 0.25 sign(z) term [m].
        #[serde(default)]
        surface_offset_m: f64,
        /// Target yaw [rad].
        #[serde(default)]
        yaw_rad: f64,
    },
    /// Waypoint legs flown the way the mission navigator (`firmware_core::autopilot::navigator`)
    /// flies them: a target moving from each waypoint to the next at `speed_m_s` horizontally
    /// (`vertical_speed_m_s` vertically, whichever takes longer sets the leg time) with its velocity
    /// as feed-forward, then held at the waypoint for `dwell_s`. `moving = false` jumps the target
    /// to the leg's end at the leg's start instead (a fixed far target). A leg across the surface
    /// is handed to the controller as its fixed end for `cross_time_s`, as the navigator does.
    Legs {
        /// Waypoints [m], ENU; the path starts at the first (normally the start position).
        waypoints_enu_m: Vec<[f64; 3]>,
        /// Horizontal speed of the moving target [m/s] (the navigator's NAV_WATER_SPD default).
        #[serde(default = "default_leg_speed")]
        speed_m_s: f64,
        /// Vertical speed of the moving target [m/s] (the navigator's NAV_CLIMB_SPD default).
        #[serde(default = "default_leg_vertical_speed")]
        vertical_speed_m_s: f64,
        /// Time the target waits at each waypoint after arriving [s].
        #[serde(default)]
        dwell_s: f64,
        /// Moving target with feed-forward (true) or a fixed target at the leg's end (false).
        #[serde(default = "yes")]
        moving: bool,
        /// Time given to a leg that crosses the surface [s].
        #[serde(default = "default_cross_time")]
        cross_time_s: f64,
        /// Target yaw [rad].
        #[serde(default)]
        yaw_rad: f64,
        /// Where "at the waypoint" starts, for the summary [m].
        #[serde(default = "default_tolerance")]
        tolerance_m: f64,
    },
}

/// serde default `true` (also used by the scenario file's `[start] armed`).
pub(super) fn yes() -> bool {
    true
}

fn default_tolerance() -> f64 {
    0.25
}

fn default_leg_speed() -> f64 {
    0.5
}

fn default_leg_vertical_speed() -> f64 {
    1.0
}

fn default_cross_time() -> f64 {
    20.0
}

/// Largest magnitude of any number of a trajectory (1000 km, 10^6 rad/s, 10^6 s): far beyond any
/// scenario, and small enough that its setpoints stay finite in the controller's f32.
pub const MAX_MAGNITUDE: f64 = 1e6;

/// One leg of a [`Trajectory::Legs`] path, with its timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    /// Start waypoint [m].
    pub from_enu_m: [f64; 3],
    /// End waypoint [m].
    pub to_enu_m: [f64; 3],
    /// When the target leaves `from` [s].
    pub start_s: f64,
    /// When the moving target arrives at `to` [s].
    pub arrive_s: f64,
    /// When the next leg starts (arrival + dwell) [s].
    pub end_s: f64,
    /// The leg crosses the surface (flown as a fixed target).
    pub crossing: bool,
}

impl Leg {
    /// Straight-line length [m].
    pub fn length_m(&self) -> f64 {
        dist3(self.from_enu_m, self.to_enu_m)
    }
}

/// Distance between two points [m].
pub(super) fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The base position and velocity of a sine trajectory at `t_s` (Section 5.3): per axis
/// a sin(w t + phase) + offset and its derivative, one `sin_cos` per distinct (w, phase) (the
/// paper's y and z share theirs).
pub(super) fn sine_base(
    a: &[f64; 3],
    w: &[f64; 3],
    ph: &[f64; 3],
    o: &[f64; 3],
    t_s: f64,
) -> ([f64; 3], [f64; 3]) {
    let mut sc = [(0.0f64, 0.0f64); 3];
    for i in 0..3 {
        sc[i] = match (0..i).find(|&j| w[j] == w[i] && ph[j] == ph[i]) {
            Some(j) => sc[j],
            None => (w[i] * t_s + ph[i]).sin_cos(),
        };
    }
    let mut base = [0.0f64; 3];
    let mut vel = [0.0f64; 3];
    for i in 0..3 {
        base[i] = a[i] * sc[i].0 + o[i];
        vel[i] = a[i] * w[i] * sc[i].1;
    }
    (base, vel)
}

/// The setpoint of a [`Trajectory::Sine`] (its `surface_offset_m`, `yaw_rad`) from its base
/// position and velocity at the instant (what [`sine_base`] gives; a [`super::SetpointTable`]
/// keeps them): the paper's 0.25 sign(z) on z, the f32 the controller takes.
pub(super) fn sine_setpoint(
    surface_offset_m: f64,
    yaw_rad: f64,
    base: [f64; 3],
    vel: [f64; 3],
    z_m: f64,
    eps_m: f64,
) -> (Setpoint, [f64; 3]) {
    let side = if z_m.abs() >= eps_m {
        z_m
    } else {
        // Inside the layer: the side the base trajectory is heading to.
        if base[2] != 0.0 {
            base[2]
        } else {
            vel[2]
        }
    };
    let mut p = base;
    p[2] += surface_offset_m * if side < 0.0 { -1.0 } else { 1.0 };
    (
        Setpoint {
            position_enu_m: [p[0] as f32, p[1] as f32, p[2] as f32],
            velocity_enu_m_s: [vel[0] as f32, vel[1] as f32, vel[2] as f32],
            yaw_rad: yaw_rad as f32,
        },
        base,
    )
}

impl Trajectory {
    /// Setpoint at `t_s` for a vehicle at altitude `z_m`, with layer half-thickness `eps_m`; also
    /// the ideal position (the base trajectory, for plots).
    pub fn setpoint(&self, t_s: f64, z_m: f64, eps_m: f64) -> (Setpoint, [f64; 3]) {
        match self {
            Trajectory::Step {
                target_enu_m,
                yaw_rad,
                ..
            } => {
                let p = target_enu_m.map(|v| v as f32);
                (
                    Setpoint {
                        position_enu_m: p,
                        velocity_enu_m_s: [0.0; 3],
                        yaw_rad: *yaw_rad as f32,
                    },
                    *target_enu_m,
                )
            }
            Trajectory::Sine {
                amplitude_m: a,
                omega_rad_s: w,
                phase_rad: ph,
                offset_m: o,
                surface_offset_m,
                yaw_rad,
            } => {
                let (base, vel) = sine_base(a, w, ph, o, t_s);
                sine_setpoint(*surface_offset_m, *yaw_rad, base, vel, z_m, eps_m)
            }
            Trajectory::Legs {
                waypoints_enu_m,
                moving,
                yaw_rad,
                ..
            } => {
                let sp = |p: [f64; 3], v: [f64; 3]| Setpoint {
                    position_enu_m: p.map(|x| x as f32),
                    velocity_enu_m_s: v.map(|x| x as f32),
                    yaw_rad: *yaw_rad as f32,
                };
                let last = waypoints_enu_m.last().copied().unwrap_or([0.0; 3]);
                for leg in self.legs() {
                    if t_s >= leg.end_s {
                        continue;
                    }
                    let (a, b) = (leg.from_enu_m, leg.to_enu_m);
                    if t_s < leg.start_s {
                        return (sp(a, [0.0; 3]), a);
                    }
                    if t_s >= leg.arrive_s {
                        return (sp(b, [0.0; 3]), b);
                    }
                    let dur = leg.arrive_s - leg.start_s;
                    let f = (t_s - leg.start_s) / dur;
                    let carrot: [f64; 3] = std::array::from_fn(|i| a[i] + (b[i] - a[i]) * f);
                    if leg.crossing || !*moving {
                        return (sp(b, [0.0; 3]), carrot);
                    }
                    let vel: [f64; 3] = std::array::from_fn(|i| (b[i] - a[i]) / dur);
                    return (sp(carrot, vel), carrot);
                }
                (sp(last, [0.0; 3]), last)
            }
        }
    }

    /// The legs of a [`Trajectory::Legs`] path with their timing (empty for other kinds). Leg time
    /// is the navigator's: max(horizontal length / speed, vertical length / vertical speed).
    pub fn legs(&self) -> Vec<Leg> {
        let Trajectory::Legs {
            waypoints_enu_m: w,
            speed_m_s,
            vertical_speed_m_s,
            dwell_s,
            cross_time_s,
            ..
        } = self
        else {
            return Vec::new();
        };
        let mut t = 0.0;
        w.windows(2)
            .map(|p| {
                let (a, b) = (p[0], p[1]);
                let crossing = (a[2] < 0.0) != (b[2] < 0.0);
                let dxy = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                let dur = if crossing {
                    *cross_time_s
                } else {
                    (dxy / speed_m_s).max((b[2] - a[2]).abs() / vertical_speed_m_s)
                };
                // a zero-length leg still takes a moment, so every leg has a start and an arrival
                let dur = dur.max(1e-3);
                let leg = Leg {
                    from_enu_m: a,
                    to_enu_m: b,
                    start_s: t,
                    arrive_s: t + dur,
                    end_s: t + dur + dwell_s,
                    crossing,
                };
                t = leg.end_s;
                leg
            })
            .collect()
    }

    /// Refuse a trajectory that cannot be flown; `origin` names the file in the error.
    pub(super) fn validate(&self, origin: &str) -> anyhow::Result<()> {
        // Every number finite and of a sane size, or the f32 setpoints (and sin(w t)) are not.
        let numbers: Vec<f64> = match self {
            Trajectory::Step {
                target_enu_m,
                yaw_rad,
                tolerance_m,
            } => [target_enu_m.as_slice(), &[*yaw_rad, *tolerance_m]].concat(),
            Trajectory::Sine {
                amplitude_m,
                omega_rad_s,
                phase_rad,
                offset_m,
                surface_offset_m,
                yaw_rad,
            } => [
                amplitude_m.as_slice(),
                omega_rad_s,
                phase_rad,
                offset_m,
                &[*surface_offset_m, *yaw_rad],
            ]
            .concat(),
            Trajectory::Legs {
                waypoints_enu_m,
                speed_m_s,
                vertical_speed_m_s,
                dwell_s,
                cross_time_s,
                yaw_rad,
                tolerance_m,
                ..
            } => {
                if waypoints_enu_m.len() < 2 || waypoints_enu_m.len() > 1000 {
                    bail!("{origin}: legs need 2 to 1000 waypoints");
                }
                if !waypoints_enu_m.iter().flatten().all(|v| v.is_finite()) {
                    bail!("{origin}: waypoints must be finite");
                }
                for (k, v) in [
                    ("speed_m_s", speed_m_s),
                    ("vertical_speed_m_s", vertical_speed_m_s),
                    ("cross_time_s", cross_time_s),
                    ("tolerance_m", tolerance_m),
                ] {
                    if !(v.is_finite() && *v > 0.0) {
                        bail!("{origin}: {k} must be finite and > 0");
                    }
                }
                if !(dwell_s.is_finite() && *dwell_s >= 0.0 && yaw_rad.is_finite()) {
                    bail!("{origin}: dwell_s must be finite and >= 0, yaw_rad finite");
                }
                let scalars = [
                    *speed_m_s,
                    *vertical_speed_m_s,
                    *dwell_s,
                    *cross_time_s,
                    *yaw_rad,
                    *tolerance_m,
                ];
                let mut all: Vec<f64> = waypoints_enu_m.iter().flatten().copied().collect();
                all.extend(scalars);
                all
            }
        };
        if !numbers
            .iter()
            .all(|v| v.is_finite() && v.abs() <= MAX_MAGNITUDE)
        {
            bail!("{origin}: trajectory values must be finite and within +-{MAX_MAGNITUDE:e}");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_or_huge_trajectory_values_are_refused() {
        // Found by fuzz/fuzz_targets/scenario_toml.rs: a step target of -1e308 (finite in f64)
        // was accepted and became an infinite f32 setpoint; NaN and inf were not checked at all.
        let step = |v: f64| Trajectory::Step {
            target_enu_m: [-1.0, v, -1.0],
            yaw_rad: 0.0,
            tolerance_m: 0.1,
        };
        let sine = |v: f64| Trajectory::Sine {
            amplitude_m: [1.0; 3],
            omega_rad_s: [0.5, v, 0.25],
            phase_rad: [0.0; 3],
            offset_m: [0.0; 3],
            surface_offset_m: 0.25,
            yaw_rad: 0.0,
        };
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1e308, 1e7] {
            for t in [step(v), sine(v)] {
                let e = t.validate("t.toml").unwrap_err().to_string();
                assert!(e.contains("finite and within"), "{v}: {e}");
            }
        }
        assert!(step(-1e6).validate("t.toml").is_ok());
        assert!(sine(1e6).validate("t.toml").is_ok());
        let mut far = legs(true);
        if let Trajectory::Legs {
            waypoints_enu_m, ..
        } = &mut far
        {
            waypoints_enu_m[1][0] = 1e300;
        }
        assert!(far.validate("t.toml").is_err());
    }

    #[test]
    fn sine_trajectory_takes_the_side_of_z() {
        let t = Trajectory::Sine {
            amplitude_m: [1.0; 3],
            omega_rad_s: [0.5, 0.25, 0.25],
            phase_rad: [0.0; 3],
            offset_m: [0.0; 3],
            surface_offset_m: 0.25,
            yaw_rad: 0.0,
        };
        // above the layer: + 0.25
        let (sp, ideal) = t.setpoint(1.0, 1.0, 0.25);
        assert!((sp.position_enu_m[2] as f64 - (0.25f64.sin() + 0.25)).abs() < 1e-6);
        assert!((ideal[2] - 0.25f64.sin()).abs() < 1e-12);
        // inside the layer after t = 4 pi the base is negative: - 0.25
        let (sp, _) = t.setpoint(13.0, 0.1, 0.25);
        assert!((sp.position_enu_m[2] as f64 - ((0.25f64 * 13.0).sin() - 0.25)).abs() < 1e-6);
        assert!((sp.velocity_enu_m_s[0] as f64 - 0.5 * (6.5f64).cos()).abs() < 1e-6);
    }

    fn legs(moving: bool) -> Trajectory {
        Trajectory::Legs {
            waypoints_enu_m: vec![[0.0, 0.0, -3.0], [20.0, 0.0, -3.0], [20.0, 0.0, -1.0]],
            speed_m_s: 0.5,
            vertical_speed_m_s: 1.0,
            dwell_s: 5.0,
            moving,
            cross_time_s: 20.0,
            yaw_rad: 0.0,
            tolerance_m: 0.3,
        }
    }

    #[test]
    fn legs_are_timed_like_the_navigator() {
        // leg 0: 20 m at 0.5 m/s = 40 s, then 5 s dwell; leg 1: 2 m up at 1 m/s = 2 s
        let l = legs(true).legs();
        assert_eq!(l.len(), 2);
        assert_eq!((l[0].start_s, l[0].arrive_s, l[0].end_s), (0.0, 40.0, 45.0));
        assert_eq!(
            (l[1].start_s, l[1].arrive_s, l[1].end_s),
            (45.0, 47.0, 52.0)
        );
        assert!(!l[0].crossing && (l[0].length_m() - 20.0).abs() < 1e-12);
        let (sp, ideal) = legs(true).setpoint(10.0, -3.0, 0.25);
        assert_eq!(sp.position_enu_m, [5.0, 0.0, -3.0]);
        assert_eq!(sp.velocity_enu_m_s, [0.5, 0.0, 0.0]);
        assert_eq!(ideal, [5.0, 0.0, -3.0]);
        // dwelling: at the waypoint, still
        let (sp, _) = legs(true).setpoint(42.0, -3.0, 0.25);
        assert_eq!(sp.position_enu_m, [20.0, 0.0, -3.0]);
        assert_eq!(sp.velocity_enu_m_s, [0.0; 3]);
        let (sp, _) = legs(true).setpoint(46.0, -3.0, 0.25);
        assert_eq!(sp.position_enu_m, [20.0, 0.0, -2.0]);
        assert_eq!(sp.velocity_enu_m_s, [0.0, 0.0, 1.0]);
        // after the last leg: the last waypoint
        let (sp, _) = legs(true).setpoint(1e4, -1.0, 0.25);
        assert_eq!(sp.position_enu_m, [20.0, 0.0, -1.0]);
        // fixed targets: the leg's end from its start, the moving point as the ideal
        let (sp, ideal) = legs(false).setpoint(10.0, -3.0, 0.25);
        assert_eq!(sp.position_enu_m, [20.0, 0.0, -3.0]);
        assert_eq!(sp.velocity_enu_m_s, [0.0; 3]);
        assert_eq!(ideal, [5.0, 0.0, -3.0]);
    }

    #[test]
    fn a_leg_across_the_surface_is_a_fixed_target_for_cross_time() {
        let t = |w: Vec<[f64; 3]>| Trajectory::Legs {
            waypoints_enu_m: w,
            speed_m_s: 0.5,
            vertical_speed_m_s: 1.0,
            dwell_s: 0.0,
            moving: true,
            cross_time_s: 20.0,
            yaw_rad: 0.0,
            tolerance_m: 0.3,
        };
        // -0.05 is on the water side too (z < 0): not a crossing
        let dive = t(vec![[0.0, 0.0, -0.05], [0.0, 0.0, -3.0]]);
        assert!(!dive.legs()[0].crossing);
        let cross = t(vec![[0.0, 0.0, 1.0], [0.0, 0.0, -3.0]]);
        let l = cross.legs();
        assert!(l[0].crossing && l[0].arrive_s == 20.0);
        let (sp, _) = cross.setpoint(5.0, 0.5, 0.25);
        assert_eq!(sp.position_enu_m, [0.0, 0.0, -3.0]);
        assert_eq!(sp.velocity_enu_m_s, [0.0; 3]);
    }
}
