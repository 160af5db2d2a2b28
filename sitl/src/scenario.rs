//! Headless closed-loop scenarios (`sitl scenario NAME|FILE [--out DIR] [--no-plots]`).
//!
//! A scenario is data (`params/scenarios/NAME.toml`): start state, a setpoint trajectory, optional
//! firmware parameter overrides (`[params]`) and plant overlays (`[plant]`, same sections as
//! `params/chen2019.toml`). The runner flies `firmware_core::flight::FlightController` against
//! the plant in lock-step, in simulated time, as fast as the CPU goes; it streams the state CSV
//! that `sitl run` also writes ([`crate::sim::state_csv`]: full state, setpoints, U1-U4, rotor
//! speeds in rad/s and rpm = Omega 60 / (2 pi), arm angle, mode), and writes a summary and the
//! PNG plots of [`crate::plot`].

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use firmware_core::flight::{FlightController, MediumMode, Setpoint};
use firmware_core::params::{Param, ParamStore};
use nalgebra::Vector3;
use serde::Deserialize;

use crate::bridge;
use crate::plant::{Plant, PlantState, VehicleParams};
use crate::sim::state_csv::{FirmwareView, StateCsv};

pub use crate::sim::state_csv::rpm;

/// Arguments of `sitl scenario`.
#[derive(clap::Args, Debug)]
pub struct ScenarioArgs {
    /// Scenario name (params/scenarios/NAME.toml, or a bundled one) or a path to a TOML file.
    pub scenario: String,
    /// Output directory (default: out/scenarios/NAME).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    #[command(flatten)]
    pub params: crate::cli::ParamArgs,
}

/// The scenarios shipped in `params/scenarios/`, compiled in so tests and benches need no files.
pub const BUNDLED: [(&str, &str); 6] = [
    (
        "air-step",
        include_str!("../../params/scenarios/air-step.toml"),
    ),
    (
        "water-step",
        include_str!("../../params/scenarios/water-step.toml"),
    ),
    (
        "cross-medium",
        include_str!("../../params/scenarios/cross-medium.toml"),
    ),
    (
        "water-long-leg",
        include_str!("../../params/scenarios/water-long-leg.toml"),
    ),
    (
        "water-long-leg-nav",
        include_str!("../../params/scenarios/water-long-leg-nav.toml"),
    ),
    (
        "air-long-leg",
        include_str!("../../params/scenarios/air-long-leg.toml"),
    ),
];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    #[serde(default)]
    description: String,
    duration_s: f64,
    #[serde(default)]
    control_rate_hz: Option<f64>,
    #[serde(default)]
    log_rate_hz: Option<f64>,
    start: StartFile,
    trajectory: Trajectory,
    #[serde(default)]
    params: BTreeMap<String, f64>,
    #[serde(default)]
    plant: Option<toml::Table>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StartFile {
    position_enu_m: [f64; 3],
    #[serde(default)]
    floating: bool,
    #[serde(default)]
    euler_rad: [f64; 3],
    #[serde(default)]
    arm_angle_rad: f64,
    #[serde(default = "yes")]
    armed: bool,
}

fn yes() -> bool {
    true
}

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

fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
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
                // One sin_cos per distinct (w, phase): the paper's y and z share theirs.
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
                        yaw_rad: *yaw_rad as f32,
                    },
                    base,
                )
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

    fn validate(&self, origin: &str) -> anyhow::Result<()> {
        if let Trajectory::Legs {
            waypoints_enu_m,
            speed_m_s,
            vertical_speed_m_s,
            dwell_s,
            cross_time_s,
            yaw_rad,
            tolerance_m,
            ..
        } = self
        {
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
        }
        Ok(())
    }
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Simulated duration [s].
    pub duration_s: f64,
    /// Controller rate [Hz] (default: every plant step).
    pub control_rate_hz: Option<f64>,
    /// CSV rows per second.
    pub log_rate_hz: f64,
    /// Start position [m]; z replaced by the floating altitude if `floating`.
    pub start_position_enu_m: [f64; 3],
    /// Start floating at rest on the surface.
    pub floating: bool,
    /// Start attitude [rad].
    pub start_euler_rad: [f64; 3],
    /// Start arm angle [rad].
    pub start_arm_angle_rad: f64,
    /// Armed for the whole run.
    pub armed: bool,
    /// Setpoints.
    pub trajectory: Trajectory,
    /// Firmware parameter overrides (name -> value).
    pub params: BTreeMap<String, f64>,
    /// Plant overlay as TOML text (sections of params/chen2019.toml).
    pub plant_overlay: Option<String>,
    /// Where it came from.
    pub origin: String,
}

impl Scenario {
    /// Parse and validate a scenario file's text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> anyhow::Result<Scenario> {
        let f: ScenarioFile =
            toml::from_str(text).with_context(|| format!("{origin}: invalid scenario"))?;
        if !(f.duration_s.is_finite() && f.duration_s > 0.0 && f.duration_s <= 3600.0) {
            bail!("{origin}: duration_s must be in (0, 3600]");
        }
        for r in [f.control_rate_hz, f.log_rate_hz].into_iter().flatten() {
            if !(r.is_finite() && r > 0.0 && r <= 100_000.0) {
                bail!("{origin}: rates must be in (0, 100000] Hz");
            }
        }
        let finite = f
            .start
            .position_enu_m
            .iter()
            .chain(f.start.euler_rad.iter())
            .all(|v| v.is_finite())
            && f.start.arm_angle_rad.is_finite();
        if !finite {
            bail!("{origin}: start values must be finite");
        }
        f.trajectory.validate(origin)?;
        for (k, v) in &f.params {
            let Some(p) = Param::from_name(k) else {
                bail!("{origin}: [params] {k}: no such firmware parameter");
            };
            if !p.def().accepts(*v as f32) {
                bail!("{origin}: [params] {k} = {v}: out of range");
            }
        }
        Ok(Scenario {
            name: f.name,
            description: f.description,
            duration_s: f.duration_s,
            control_rate_hz: f.control_rate_hz,
            log_rate_hz: f.log_rate_hz.unwrap_or(100.0),
            start_position_enu_m: f.start.position_enu_m,
            floating: f.start.floating,
            start_euler_rad: f.start.euler_rad,
            start_arm_angle_rad: f.start.arm_angle_rad,
            armed: f.start.armed,
            trajectory: f.trajectory,
            params: f.params,
            plant_overlay: f.plant.map(|t| toml::to_string(&t).unwrap_or_default()),
            origin: origin.to_string(),
        })
    }

    /// A bundled scenario by name.
    pub fn bundled(name: &str) -> Option<Scenario> {
        BUNDLED.iter().find(|(n, _)| *n == name).map(|(n, text)| {
            Scenario::from_toml_str(text, &format!("bundled {n}"))
                .expect("bundled scenarios are valid (tested)")
        })
    }

    /// `NAME` or `FILE`: an existing file path, else params/scenarios/NAME.toml, else a bundled one.
    pub fn load(name_or_path: &str) -> anyhow::Result<Scenario> {
        let as_path = Path::new(name_or_path);
        let candidates = [
            as_path.to_path_buf(),
            Path::new("params/scenarios").join(format!("{name_or_path}.toml")),
        ];
        for p in candidates {
            if p.is_file() {
                let text = std::fs::read_to_string(&p)
                    .with_context(|| format!("{}: cannot read", p.display()))?;
                return Scenario::from_toml_str(&text, &p.display().to_string());
            }
        }
        Scenario::bundled(name_or_path).with_context(|| {
            let names: Vec<&str> = BUNDLED.iter().map(|(n, _)| *n).collect();
            format!(
                "no scenario `{name_or_path}` (file, params/scenarios/, bundled: {})",
                names.join(", ")
            )
        })
    }

    /// The plant parameters for this scenario: `base` with the scenario's `[plant]` overlay.
    pub fn vehicle(&self, base: &VehicleParams) -> anyhow::Result<VehicleParams> {
        match &self.plant_overlay {
            None => Ok(base.clone()),
            Some(text) => Ok(VehicleParams::with_layers(
                &base.to_toml_string(),
                "effective vehicle parameters",
                &[(text.clone(), format!("{} [plant]", self.origin))],
                &[],
            )?),
        }
    }

    /// The firmware parameters: defaults, the vehicle model from the plant, the scenario's [params].
    pub fn firmware_params(&self, vehicle: &VehicleParams) -> anyhow::Result<ParamStore> {
        let mut store = ParamStore::new();
        bridge::apply_vehicle_params(&mut store, vehicle)?;
        for (k, v) in &self.params {
            let p = Param::from_name(k).ok_or_else(|| {
                anyhow::anyhow!("{}: [params] {k}: no such parameter", self.origin)
            })?;
            store
                .set(p, *v as f32)
                .map_err(|e| anyhow::anyhow!("{}: [params] {k} = {v}: {e:?}", self.origin))?;
        }
        Ok(store)
    }

    /// The plant's start state.
    pub fn start_state(&self, vehicle: &VehicleParams) -> PlantState {
        let mut p = self.start_position_enu_m;
        if self.floating {
            p[2] = crate::plant::floating_altitude_m(vehicle);
        }
        let mut s = PlantState::at_rest(Vector3::from(p), self.start_euler_rad);
        s.arm_angle_rad = self.start_arm_angle_rad;
        s
    }
}

/// One logged instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulated time [s].
    pub t_s: f64,
    /// Medium mode after this step's controller update.
    pub mode: MediumMode,
    /// Position [m], ENU.
    pub position_enu_m: [f64; 3],
    /// Velocity [m/s], ENU.
    pub velocity_enu_m_s: [f64; 3],
    /// Roll, pitch, yaw [rad].
    pub euler_rad: [f64; 3],
    /// Body rates [rad/s].
    pub rates_body_rad_s: [f64; 3],
    /// Scenario setpoint [m].
    pub setpoint_enu_m: [f64; 3],
    /// Ideal (base) trajectory point [m].
    pub ideal_enu_m: [f64; 3],
    /// Target after the firmware's shaping for the mode [m].
    pub target_enu_m: [f64; 3],
    /// Desired roll, pitch, yaw [rad].
    pub attitude_sp_rad: [f64; 3],
    /// U1..U4 of the rotor commands [N, N m].
    pub effort: [f64; 4],
    /// Rotor speeds [rad/s] (plant state).
    pub rotor_omega_rad_s: [f64; 4],
    /// Arm angle [rad] (plant state).
    pub arm_angle_rad: f64,
    /// Arm angle command [rad].
    pub arm_cmd_rad: f64,
    /// ks of eq. (20).
    pub ks: f64,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct Run {
    /// The scenario.
    pub scenario: Scenario,
    /// Logged samples at `log_rate_hz` (and at every mode change).
    pub samples: Vec<Sample>,
    /// Mode events as (t [s], text).
    pub events: Vec<(f64, String)>,
    /// Metrics.
    pub summary: Summary,
    /// m g of the vehicle [N].
    pub weight_n: f64,
    /// Start position [m].
    pub start_enu_m: [f64; 3],
}

/// Options of [`run`].
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions {
    /// Keep samples (CSV, plots, metrics); off for the speed benchmark.
    pub record: bool,
    /// Show an indicatif progress bar (hidden when stderr is not a terminal).
    pub progress: bool,
}

/// Fly the scenario against the plant with parameters `base` (plus the scenario's overlay).
pub fn run(scenario: &Scenario, base: &VehicleParams, opts: RunOptions) -> anyhow::Result<Run> {
    fly(scenario, base, opts, None::<&mut StateCsv<std::io::Sink>>)
}

/// [`run`], streaming a state CSV row to `csv` at every logged sample (`log_rate_hz` and every
/// mode change).
pub fn run_to_csv<W: std::io::Write>(
    scenario: &Scenario,
    base: &VehicleParams,
    opts: RunOptions,
    csv: &mut StateCsv<W>,
) -> anyhow::Result<Run> {
    fly(scenario, base, opts, Some(csv))
}

fn fly<W: std::io::Write>(
    scenario: &Scenario,
    base: &VehicleParams,
    opts: RunOptions,
    mut csv: Option<&mut StateCsv<W>>,
) -> anyhow::Result<Run> {
    let vehicle = scenario.vehicle(base)?;
    let store = scenario.firmware_params(&vehicle)?;
    let mut fc = FlightController::new(&store);
    let init = scenario.start_state(&vehicle);
    let start = [
        init.position_enu_m.x,
        init.position_enu_m.y,
        init.position_enu_m.z,
    ];
    let mut plant = Plant::new(vehicle.clone(), init);
    let dt = vehicle.dt_s();
    let eps = vehicle.medium.eps_m;
    let steps = (scenario.duration_s / dt).round() as u64;
    let ctrl_every = scenario
        .control_rate_hz
        .map(|hz| ((1.0 / hz) / dt).round().max(1.0) as u64)
        .unwrap_or(1);
    let log_every = ((1.0 / scenario.log_rate_hz) / dt).round().max(1.0) as u64;
    let bar = progress_bar(opts.progress && steps > 20_000, steps);
    let mut samples = Vec::with_capacity(if opts.record {
        (steps / log_every + 64) as usize
    } else {
        0
    });
    let mut events = Vec::new();
    let mut act = firmware_core::feedback::Actuators::idle(scenario.start_arm_angle_rad as f32);
    let mut input = bridge::plant_input(&act);
    let mut last_mode = fc.medium();
    let mut sp = Setpoint {
        position_enu_m: [0.0; 3],
        velocity_enu_m_s: [0.0; 3],
        yaw_rad: 0.0,
    };
    let mut ideal = [0.0f64; 3];
    let log = opts.record || csv.is_some();
    // Countdowns instead of n % k: a 64-bit division per step costs more than the rest of the loop.
    let (mut ctrl_in, mut log_in, mut bar_in) = (0u64, 0u64, 0u64);
    for n in 0..steps {
        let s = plant.state();
        if ctrl_in == 0 {
            ctrl_in = ctrl_every;
            let fb = bridge::feedback(s);
            (sp, ideal) = scenario.trajectory.setpoint(s.t_s, s.position_enu_m.z, eps);
            let now_us = (s.t_s * 1e6).round() as u64;
            act = fc.step(now_us, &fb, &sp, scenario.armed);
            input = bridge::plant_input(&act);
            while let Some(e) = fc.take_event() {
                events.push((s.t_s, e.to_string()));
            }
        }
        ctrl_in -= 1;
        let mode = fc.medium();
        if log && (log_in == 0 || mode != last_mode) {
            let sp_m = sp.position_enu_m.map(f64::from);
            if opts.record {
                samples.push(sample(s, &fc, &input, (sp_m, ideal)));
            }
            if let Some(csv) = csv.as_deref_mut() {
                let st = fc.status();
                let fw = FirmwareView {
                    effort: Some(fc.last_effort()),
                    setpoint: Some((sp.position_enu_m, sp.yaw_rad)),
                    target_enu_m: Some(st.target_enu_m),
                    attitude_sp_rad: Some(st.attitude_sp_rad),
                    medium: Some((mode.name(), mode.number())),
                    flight_mode: None,
                    armed: Some(scenario.armed),
                };
                csv.write_row(s, &act, plant.medium_ks(), &fw, Some(ideal))
                    .context("cannot write the state CSV")?;
            }
        }
        log_in = if log_in == 0 {
            log_every - 1
        } else {
            log_in - 1
        };
        last_mode = mode;
        plant.step(&input);
        if bar_in == 0 {
            bar_in = 10_000;
            bar.set_position(n);
        }
        bar_in -= 1;
    }
    bar.finish_and_clear();
    let weight_n = vehicle.vehicle.mass_kg * vehicle.medium.gravity_m_s2;
    let summary = Summary::compute(scenario, &samples, start, weight_n, eps);
    Ok(Run {
        scenario: scenario.clone(),
        samples,
        events,
        summary,
        weight_n,
        start_enu_m: start,
    })
}

fn progress_bar(show: bool, steps: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(steps);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:40} {percent:>3}% simulated, {elapsed} elapsed",
    ) {
        bar.set_style(style);
    }
    bar
}

fn sample(
    s: &PlantState,
    fc: &FlightController,
    input: &crate::plant::PlantInput,
    sp: ([f64; 3], [f64; 3]),
) -> Sample {
    let st = fc.status();
    let v = s.velocity_enu_m_s();
    let e = fc.last_effort();
    Sample {
        t_s: s.t_s,
        mode: fc.medium(),
        position_enu_m: [s.position_enu_m.x, s.position_enu_m.y, s.position_enu_m.z],
        velocity_enu_m_s: [v.x, v.y, v.z],
        euler_rad: s.euler_rad(),
        rates_body_rad_s: [
            s.rates_body_rad_s.x,
            s.rates_body_rad_s.y,
            s.rates_body_rad_s.z,
        ],
        setpoint_enu_m: sp.0,
        ideal_enu_m: sp.1,
        target_enu_m: st.target_enu_m.map(f64::from),
        attitude_sp_rad: st.attitude_sp_rad.map(f64::from),
        effort: e.map(f64::from),
        rotor_omega_rad_s: s.rotor_omega_rad_s,
        arm_angle_rad: s.arm_angle_rad,
        arm_cmd_rad: input.arm_angle_cmd_rad,
        ks: f64::from(st.ks),
    }
}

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

/// Run `sitl scenario`.
pub fn main(args: ScenarioArgs) -> anyhow::Result<()> {
    let scenario = Scenario::load(&args.scenario)?;
    let base = VehicleParams::load(&args.params)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out/scenarios").join(&scenario.name));
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create", out.display()))?;
    let csv = out.join(format!("{}.csv", scenario.name));
    let file =
        std::fs::File::create(&csv).with_context(|| format!("{}: cannot create", csv.display()))?;
    let mut rows =
        StateCsv::new(file).with_context(|| format!("{}: cannot write", csv.display()))?;
    let wall = std::time::Instant::now();
    let run = run_to_csv(
        &scenario,
        &base,
        RunOptions {
            record: true,
            progress: true,
        },
        &mut rows,
    )?;
    let elapsed = wall.elapsed().as_secs_f64();
    rows.into_inner()
        .and_then(|f| f.sync_all())
        .with_context(|| format!("{}: cannot write", csv.display()))?;
    let mut text = format!(
        "scenario            {} ({})\nsimulated           {:.1} s in {:.3} s wall ({:.0}x real time, with logging)\n",
        scenario.name,
        scenario.description,
        scenario.duration_s,
        elapsed,
        scenario.duration_s / elapsed.max(1e-9)
    );
    text.push_str(&run.summary.text(run.weight_n));
    text.push_str("events:\n");
    for (t, e) in &run.events {
        let _ = writeln!(text, "  {t:8.3} s  {e}");
    }
    std::fs::write(out.join("summary.txt"), &text)?;
    print!("{text}");
    println!("csv                 {}", csv.display());
    if !args.no_plots {
        for p in crate::plot::plot_run(&run, &out)? {
            println!("plot                {}", p.display());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_scenarios_parse() {
        for (name, _) in BUNDLED {
            let s = Scenario::bundled(name).unwrap();
            assert_eq!(s.name, name);
        }
    }

    #[test]
    fn bad_scenarios_are_refused_with_the_reason() {
        let base = BUNDLED[0].1;
        let e = Scenario::from_toml_str(&base.replace("duration_s = ", "duration_s = -"), "t")
            .unwrap_err();
        assert!(format!("{e:#}").contains("duration_s"), "{e:#}");
        let e = Scenario::from_toml_str(&format!("{base}\n[params]\nNOPE_PARAM = 1.0\n"), "t")
            .unwrap_err();
        assert!(format!("{e:#}").contains("NOPE_PARAM"), "{e:#}");
        let e = Scenario::from_toml_str("name = 1", "t").unwrap_err();
        assert!(format!("{e:#}").contains("invalid scenario"));
    }

    #[test]
    fn floating_altitude_matches_the_spec() {
        // ks = 1.2 / (1000 * 2e-3) = 0.6 -> h = 0.25 (1 - 1.2) = -0.05 m
        let h = crate::plant::floating_altitude_m(&VehicleParams::chen2019());
        assert!((h + 0.05).abs() < 1e-12);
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

    #[test]
    fn bad_legs_are_refused() {
        let head = "name = \"x\"\nduration_s = 10.0\n[start]\nposition_enu_m = [0.0, 0.0, -3.0]\n\
[trajectory]\nkind = \"legs\"\n";
        let ok = format!("{head}waypoints_enu_m = [[0.0, 0.0, -3.0], [1.0, 0.0, -3.0]]\n");
        Scenario::from_toml_str(&ok, "t").unwrap();
        for (bad, why) in [
            (
                "waypoints_enu_m = [[0.0, 0.0, -3.0]]\n",
                "2 to 1000 waypoints",
            ),
            (
                "waypoints_enu_m = [[0.0, 0.0, -3.0], [1.0, 0.0, nan]]\n",
                "finite",
            ),
            (
                "waypoints_enu_m = [[0.0, 0.0, -3.0], [1.0, 0.0, -3.0]]\nspeed_m_s = 0.0\n",
                "speed_m_s",
            ),
            (
                "waypoints_enu_m = [[0.0, 0.0, -3.0], [1.0, 0.0, -3.0]]\ndwell_s = -1.0\n",
                "dwell_s",
            ),
        ] {
            let e = Scenario::from_toml_str(&format!("{head}{bad}"), "t").unwrap_err();
            assert!(format!("{e:#}").contains(why), "{bad}: {e:#}");
        }
    }

    #[test]
    fn leg_summary_measures_overshoot_cross_track_and_settling() {
        let leg = legs(true).legs()[0];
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

    #[test]
    fn rpm_conversion() {
        assert!((rpm(std::f64::consts::TAU) - 60.0).abs() < 1e-12);
        assert!((rpm(890.117_918_517_108) - 8500.0).abs() < 1e-6);
    }
}
