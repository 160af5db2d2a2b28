//! The fly loop: a scenario's trajectory through `firmware_core::flight::FlightController` against
//! the plant, in lock-step and simulated time, as fast as the CPU goes. Optional sinks: the
//! in-memory samples (for the summary and plots) and the state CSV ([`crate::sim::state_csv`]).

use anyhow::Context;
use firmware_core::flight::{FlightController, Setpoint};
use firmware_core::params::ParamStore;

use super::file::Scenario;
use super::record::Sample;
use super::setpoint_table::SetpointTable;
use super::summary::Summary;
use crate::bridge;
use crate::plant::{Plant, PlantState, VehicleParams};
use crate::sim::state_csv::{FirmwareView, StateCsv};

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
    /// Half-thickness eps of the run's transition layer [m] (its vehicle parameters).
    pub layer_eps_m: f64,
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
    let (vehicle, firmware) = setup(scenario, base)?;
    fly(
        scenario,
        &vehicle,
        &firmware,
        opts,
        None::<&mut StateCsv<std::io::Sink>>,
        None,
    )
}

/// [`run`], streaming a state CSV row to `csv` at every logged sample (`log_rate_hz` and every
/// mode change).
pub fn run_to_csv<W: std::io::Write>(
    scenario: &Scenario,
    base: &VehicleParams,
    opts: RunOptions,
    csv: &mut StateCsv<W>,
) -> anyhow::Result<Run> {
    let (vehicle, firmware) = setup(scenario, base)?;
    fly(scenario, &vehicle, &firmware, opts, Some(csv), None)
}

/// The scenario's plant parameters (`base` with its `[plant]` overlay) and firmware parameters
/// (defaults, the vehicle model, its `[params]`): the inputs of [`fly`].
pub fn setup(
    scenario: &Scenario,
    base: &VehicleParams,
) -> anyhow::Result<(VehicleParams, ParamStore)> {
    let vehicle = scenario.vehicle(base)?;
    let firmware = scenario.firmware_params(&vehicle)?;
    Ok((vehicle, firmware))
}

/// The loop: fly `scenario`'s start state and trajectory with the plant parameters `vehicle` and
/// the firmware parameters `firmware` (both as given: [`setup`] makes the scenario's own; a caller
/// may change either first), in lock-step, in simulated time. A function of its inputs only: the
/// same inputs give the same [`Run`] and the same CSV bytes. `csv`, if given, gets a state CSV row
/// at every logged sample; `opts.record` keeps the samples (and so the summary's metrics).
/// `setpoints`, if given and made of `scenario.trajectory` (a campaign's [`SetpointTable`],
/// shared by its runs; a table of another trajectory is not used), gives the same setpoints with
/// fewer computed.
pub fn fly<W: std::io::Write>(
    scenario: &Scenario,
    vehicle: &VehicleParams,
    firmware: &ParamStore,
    opts: RunOptions,
    csv: Option<&mut StateCsv<W>>,
    setpoints: Option<&SetpointTable>,
) -> anyhow::Result<Run> {
    fly_with(scenario, vehicle, firmware, opts, csv, setpoints, None)
}

/// [`run_to_csv`] with the flight controller in the PIL image (`sitl scenario --pil`): the
/// plant flies the image's commands, each checked equal to the host build's; also the image's
/// budget report.
pub fn run_to_csv_pil<W: std::io::Write>(
    scenario: &Scenario,
    base: &VehicleParams,
    opts: RunOptions,
    csv: Option<&mut StateCsv<W>>,
) -> anyhow::Result<(Run, crate::pil::Budget)> {
    let (vehicle, firmware) = setup(scenario, base)?;
    let mut pil = crate::pil::PilController::start(&firmware)?;
    let run = fly_with(
        scenario,
        &vehicle,
        &firmware,
        opts,
        csv,
        None,
        Some(&mut pil),
    )?;
    Ok((run, pil.finish()?))
}

/// [`fly`], and with `pil` the image's commands (checked equal to the host build's).
fn fly_with<W: std::io::Write>(
    scenario: &Scenario,
    vehicle: &VehicleParams,
    firmware: &ParamStore,
    opts: RunOptions,
    mut csv: Option<&mut StateCsv<W>>,
    setpoints: Option<&SetpointTable>,
    mut pil: Option<&mut crate::pil::PilController>,
) -> anyhow::Result<Run> {
    let mut fc = FlightController::new(firmware);
    let init = scenario.start_state(vehicle);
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
    let table = setpoints.filter(|t| *t.trajectory() == scenario.trajectory);
    // Countdowns instead of n % k: a 64-bit division per step costs more than the rest of the loop.
    let (mut ctrl_in, mut log_in, mut bar_in) = (0u64, 0u64, 0u64);
    for n in 0..steps {
        let s = plant.state();
        if ctrl_in == 0 {
            ctrl_in = ctrl_every;
            let fb = bridge::feedback_with_clearance(s, plant.clearance_m());
            let (tr, z) = (&scenario.trajectory, s.position_enu_m.z);
            (sp, ideal) = match table {
                Some(table) => table.setpoint(n, s.t_s, z, eps),
                None => tr.setpoint(s.t_s, z, eps),
            };
            let now_us = round_to_u64(s.t_s * 1e6);
            act = fc.step(now_us, &fb, &sp, scenario.armed);
            if let Some(p) = pil.as_deref_mut() {
                act = p.step(now_us, &fb, &sp, scenario.armed, &act, fc.medium().name())?;
            }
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
                csv.write_row(s, &act, plant.medium_columns(), &fw, Some(ideal))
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
        layer_eps_m: eps,
    })
}

/// `x.round() as u64` (halves away from zero, saturating, NaN to 0) without the library call
/// `round` is on x86-64 without SSE4.1: x - trunc(x) is exact, so its comparison with 0.5 decides.
fn round_to_u64(x: f64) -> u64 {
    let i = x as u64;
    if x - i as f64 >= 0.5 {
        i.saturating_add(1)
    } else {
        i
    }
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

/// The logged instant of plant state `s`, the flight controller after its step, the plant input
/// it gave and (setpoint, ideal) position [m] (also used by the campaign's mission loop).
pub fn sample(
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_to_u64_is_round_as_u64() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            1.5,
            2.5,
            0.49999999999999994,
            -0.5,
            -0.7,
            4503599627370495.5,
            4503599627370497.0,
            9007199254740993.0,
            1.8446744073709552e19,
            1.9e19,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
        ];
        // Simulated times in microseconds at the usual steps, and their neighbours.
        for n in 0..100_000u64 {
            let t = n as f64 / 1000.0 * 1e6;
            xs.extend([t, t + 0.5, t - 0.5, f64::from_bits(t.to_bits() + 1)]);
            let t = n as f64 * 0.0015 * 1e6;
            xs.extend([t, f64::from_bits(t.to_bits().saturating_sub(1))]);
        }
        // And arbitrary bit patterns (any sign, exponent and fraction).
        let mut bits = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..200_000 {
            bits = bits
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            xs.push(f64::from_bits(bits));
            // Exponents up to 2^70, where the fractions and the saturation are.
            xs.push(f64::from_bits((bits >> 12) | (((bits >> 3) % 1094) << 52)));
        }
        for x in xs {
            assert_eq!(round_to_u64(x), x.round() as u64, "{x:e}");
        }
    }

    #[test]
    fn a_setpoint_table_changes_nothing_in_a_flight() {
        let sc = Scenario::bundled("cross-medium").unwrap();
        let (vehicle, firmware) = setup(&sc, &VehicleParams::chen2019()).unwrap();
        let opts = RunOptions {
            record: true,
            progress: false,
        };
        let t0 = sc.start_state(&vehicle).t_s;
        let table = SetpointTable::new(&sc.trajectory, t0, vehicle.dt_s(), sc.duration_s).unwrap();
        let none = None::<&mut StateCsv<std::io::Sink>>;
        let with = fly(&sc, &vehicle, &firmware, opts, none, Some(&table)).unwrap();
        let without = run(&sc, &VehicleParams::chen2019(), opts).unwrap();
        assert_eq!(with.samples, without.samples);
        assert_eq!(with.events, without.events);
        // A table of another trajectory is not used: the flight is the scenario's own.
        let mut other = sc.trajectory.clone();
        if let crate::scenario::Trajectory::Sine { amplitude_m, .. } = &mut other {
            amplitude_m[0] = 2.0;
        }
        let wrong = SetpointTable::new(&other, t0, vehicle.dt_s(), sc.duration_s).unwrap();
        let none = None::<&mut StateCsv<std::io::Sink>>;
        let with_wrong = fly(&sc, &vehicle, &firmware, opts, none, Some(&wrong)).unwrap();
        assert_eq!(with_wrong.samples, without.samples);
    }

    #[test]
    fn fly_is_a_function_of_its_inputs_with_optional_sinks() {
        let sc = Scenario::bundled("air-step").unwrap();
        let base = VehicleParams::chen2019();
        let opts = RunOptions {
            record: true,
            progress: false,
        };
        let (vehicle, firmware) = setup(&sc, &base).unwrap();
        let a = fly(
            &sc,
            &vehicle,
            &firmware,
            opts,
            None::<&mut StateCsv<std::io::Sink>>,
            None,
        )
        .unwrap();
        assert_eq!(a.samples, run(&sc, &base, opts).unwrap().samples);
        // Changed plant parameters (what a dispersed run passes) change the flight; the CSV sink
        // gets a row per recorded sample.
        let mut heavier = vehicle.clone();
        heavier.vehicle.mass_kg *= 1.1;
        heavier.medium.eps_m *= 2.0;
        let mut csv = StateCsv::new(Vec::new()).unwrap();
        let b = fly(&sc, &heavier, &firmware, opts, Some(&mut csv), None).unwrap();
        assert_ne!(a.samples, b.samples);
        assert_eq!(csv.rows() as usize, b.samples.len());
        assert!((b.weight_n - 1.1 * a.weight_n).abs() < 1e-9);
        // The crossing figure's layer band is the run's own eps, not the bundled vehicle's.
        assert_eq!(a.layer_eps_m, vehicle.medium.eps_m);
        assert_eq!(
            crate::scenario::command::plot_series(&b).layer_eps_m,
            2.0 * vehicle.medium.eps_m
        );
        // Without recording nor CSV nothing is kept, and the summary has no samples to read.
        let quiet = RunOptions {
            record: false,
            progress: false,
        };
        let c = fly(
            &sc,
            &vehicle,
            &firmware,
            quiet,
            None::<&mut StateCsv<std::io::Sink>>,
            None,
        )
        .unwrap();
        assert!(c.samples.is_empty());
        assert_eq!(c.summary, Summary::default());
    }
}
