//! Issue 8 item 5 in closed loop (simulated time, the real scenario code): the firmware keeps the
//! nominal model (`firmware_model = "nominal"`) while the plant differs by one error or a few at
//! once (tests/data/robust/cases.toml), with the robust laws on (the defaults):
//!
//! - air-step, water-step and the 4 m dive (tests/data/robust/water-dive.toml), run 30 s: reached
//!   as issue 3 asks (air within 0.25 m of T by 5 s; water within 0.1 m by 10 s; the dive within
//!   0.1 m by 20 s), overshoot past T along the path <= 0.15 m, hold error 20-30 s <= 0.05 m;
//! - cross-medium: down through the surface and back up with a full arm flip each way, tilt
//!   < 0.6 rad, tracking RMS against the setpoint from 3 s after each crossing (pure AIR or WATER
//!   mode, target not reshaped for a crossing) <= 0.05 m in air and in water, and in water from
//!   5 s too, for every case.
//!
//! The same cases with the paper's laws (`SMC_*_ROBUST = 0`) are flown for the before/after table
//! of docs/control.md (`cargo test --release -p sitl --test robust_targets -- --nocapture`); those
//! are printed, not asserted: the paper's laws miss these targets, which is the issue.

use std::fmt::Write as _;
use std::path::Path;

use firmware_core::flight::MediumMode;
use sitl::plant::VehicleParams;
use sitl::scenario::{run, RunOptions, Sample, Scenario, BUNDLED};

const CASES: &str = include_str!("data/robust/cases.toml");
const WATER_DIVE: &str = include_str!("data/robust/water-dive.toml");

/// Step scenarios run this long, so the hold is measured over 20-30 s as in issue 8's table.
const STEP_DURATION_S: f64 = 30.0;
const HOLD_FROM_S: f64 = 20.0;
const MAX_OVERSHOOT_M: f64 = 0.15;
const MAX_HOLD_ERROR_M: f64 = 0.05;
const MAX_TILT_RAD: f64 = 0.6;
const MAX_TRACKING_RMS_M: f64 = 0.05;
const SETTLE_AFTER_CROSSING_S: f64 = 3.0;
const LATE_SETTLE_AFTER_CROSSING_S: f64 = 5.0;

#[derive(serde::Deserialize)]
struct CaseFile {
    case: Vec<Case>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    scenarios: Vec<String>,
    #[serde(default)]
    overlay: Option<String>,
    #[serde(default)]
    plant: Option<toml::Table>,
}

/// What one run measured.
#[derive(Debug, Clone, Copy)]
enum Measured {
    Step {
        /// Within the issue-3 distance of T by the issue-3 time.
        reached: bool,
        overshoot_m: f64,
        hold_error_m: f64,
    },
    Cross {
        flips_both_ways: bool,
        peak_tilt_rad: f64,
        rms_air_m: f64,
        rms_water_m: f64,
        /// Water RMS from 5 s after the crossing.
        rms_water_5s_m: f64,
    },
}

impl Measured {
    /// The targets this run misses (empty: all met).
    fn misses(&self) -> Vec<String> {
        let mut m = Vec::new();
        match *self {
            Measured::Step {
                reached,
                overshoot_m,
                hold_error_m,
            } => {
                if !reached {
                    m.push("not reached in time".to_string());
                }
                if !within(overshoot_m, MAX_OVERSHOOT_M) {
                    m.push(format!("overshoot {overshoot_m:.3} m"));
                }
                if !within(hold_error_m, MAX_HOLD_ERROR_M) {
                    m.push(format!("hold error {hold_error_m:.3} m"));
                }
            }
            Measured::Cross {
                flips_both_ways,
                peak_tilt_rad,
                rms_air_m,
                rms_water_m,
                rms_water_5s_m,
            } => {
                if !flips_both_ways {
                    m.push("no flip both ways".to_string());
                }
                if !below(peak_tilt_rad, MAX_TILT_RAD) {
                    m.push(format!("tilt {peak_tilt_rad:.3} rad"));
                }
                if !within(rms_air_m, MAX_TRACKING_RMS_M) {
                    m.push(format!("air RMS {rms_air_m:.3} m"));
                }
                if !within(rms_water_m, MAX_TRACKING_RMS_M) {
                    m.push(format!("water RMS {rms_water_m:.3} m"));
                }
                if !within(rms_water_5s_m, MAX_TRACKING_RMS_M) {
                    m.push(format!("water RMS from 5 s {rms_water_5s_m:.3} m"));
                }
            }
        }
        m
    }

    fn cells(&self) -> String {
        match *self {
            Measured::Step {
                reached,
                overshoot_m,
                hold_error_m,
            } => format!(
                "{}overshoot {overshoot_m:.3}, hold {hold_error_m:.3}",
                if reached { "" } else { "LATE, " }
            ),
            Measured::Cross {
                flips_both_ways,
                peak_tilt_rad,
                rms_air_m,
                rms_water_m,
                rms_water_5s_m,
            } => format!(
                "{}tilt {peak_tilt_rad:.2}, RMS air {rms_air_m:.3} water {rms_water_m:.3} (from 5 s {rms_water_5s_m:.3})",
                if flips_both_ways { "" } else { "NO FLIPS, " }
            ),
        }
    }
}

/// v <= max, false for NaN (a run that went wrong misses).
fn within(v: f64, max: f64) -> bool {
    v <= max
}

/// v < max, false for NaN.
fn below(v: f64, max: f64) -> bool {
    v < max
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Reach, overshoot past T along O -> T, and the hold error of a step run.
fn step_metrics(samples: &[Sample], start: [f64; 3], target: [f64; 3], name: &str) -> Measured {
    let (reach_m, by_s) = match name {
        "air-step" => (0.25, 5.0),
        "water-step" => (0.1, 10.0),
        _ => (0.1, 20.0),
    };
    let d = distance(target, start);
    let u = [0, 1, 2].map(|i| (target[i] - start[i]) / d);
    let mut overshoot_m = 0.0f64;
    let mut hold_error_m = 0.0f64;
    let mut reached = false;
    for s in samples {
        let p = s.position_enu_m;
        let past = (0..3).map(|i| (p[i] - target[i]) * u[i]).sum::<f64>();
        overshoot_m = overshoot_m.max(past);
        let e = distance(p, target);
        reached |= s.t_s <= by_s && e <= reach_m;
        if s.t_s >= HOLD_FROM_S {
            hold_error_m = hold_error_m.max(e);
        }
    }
    Measured::Step {
        reached,
        overshoot_m,
        hold_error_m,
    }
}

/// Tracking RMS (air, water) against the setpoint in each medium, from `settle_s` after the
/// vehicle came into the pure mode (the start counts as a crossing: it floats on the surface), where the firmware
/// does not reshape the target for a crossing (target == setpoint).
fn tracking_rms(samples: &[Sample], settle_s: f64) -> (f64, f64) {
    let mut sums = [(0.0f64, 0u32); 2];
    let mut since_s = 0.0;
    let mut last = None;
    for s in samples {
        let pure = matches!(s.mode, MediumMode::Air | MediumMode::Water);
        if pure && last != Some(s.mode) && last.is_some() {
            since_s = s.t_s;
        }
        last = Some(s.mode);
        let shaped = distance(s.target_enu_m, s.setpoint_enu_m) > 1e-4;
        if !pure || shaped || s.t_s < since_s + settle_s {
            continue;
        }
        let k = usize::from(s.mode == MediumMode::Water);
        sums[k].0 += distance(s.position_enu_m, s.setpoint_enu_m).powi(2);
        sums[k].1 += 1;
    }
    let rms = |(sum, n): (f64, u32)| {
        if n == 0 {
            f64::INFINITY
        } else {
            (sum / f64::from(n)).sqrt()
        }
    };
    (rms(sums[0]), rms(sums[1]))
}

fn scenario_text(name: &str) -> &'static str {
    if name == "water-dive" {
        return WATER_DIVE;
    }
    BUNDLED
        .iter()
        .find(|b| b.0 == name)
        .unwrap_or_else(|| panic!("no scenario {name}"))
        .1
}

/// The plant's base parameters for a case: the bundled vehicle with its overlay file, if any.
fn base_vehicle(case: &Case) -> VehicleParams {
    let nominal = VehicleParams::chen2019();
    match &case.overlay {
        None => nominal,
        Some(file) => {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(file);
            let text = std::fs::read_to_string(&path).unwrap();
            VehicleParams::with_layers(
                &nominal.to_toml_string(),
                "chen2019",
                &[(text, file.clone())],
                &[],
            )
            .unwrap()
        }
    }
}

/// Fly one case on one scenario, the robust laws on or off.
fn fly(case: &Case, name: &str, robust: bool) -> Measured {
    // the scenario file as a user writes it: the firmware model key, the scenario, the [plant]
    let mut text = format!("firmware_model = \"nominal\"\n{}\n", scenario_text(name));
    if let Some(plant) = &case.plant {
        let mut t = toml::Table::new();
        t.insert("plant".into(), toml::Value::Table(plant.clone()));
        text.push_str(&toml::to_string(&t).unwrap());
    }
    let mut sc = Scenario::from_toml_str(&text, &format!("{} / {name}", case.name)).unwrap();
    if !robust {
        sc.use_paper_laws();
    }
    let cross = name == "cross-medium";
    if !cross {
        sc.duration_s = STEP_DURATION_S;
    }
    let opts = RunOptions {
        record: true,
        progress: false,
    };
    let r = run(&sc, &base_vehicle(case), opts).unwrap();
    if cross {
        let (rms_air_m, rms_water_m) = tracking_rms(&r.samples, SETTLE_AFTER_CROSSING_S);
        let rms_water_5s_m = tracking_rms(&r.samples, LATE_SETTLE_AFTER_CROSSING_S).1;
        let last_arm = r.samples.last().map_or(f64::NAN, |s| s.arm_angle_rad);
        Measured::Cross {
            flips_both_ways: r.summary.water_entry_s.is_some()
                && r.summary.water_exit_s.is_some()
                && (r.summary.arm_max_rad - std::f64::consts::PI).abs() < 0.05
                && last_arm.abs() < 0.05,
            peak_tilt_rad: r.summary.peak_tilt_rad,
            rms_air_m,
            rms_water_m,
            rms_water_5s_m,
        }
    } else {
        let sitl::scenario::Trajectory::Step { target_enu_m, .. } = sc.trajectory else {
            panic!("{name}: a step scenario");
        };
        step_metrics(&r.samples, r.start_enu_m, target_enu_m, name)
    }
}

#[test]
fn robust_laws_hold_the_targets_on_a_vehicle_that_is_not_their_model() {
    let cases: CaseFile = toml::from_str(CASES).unwrap();
    let mut table = String::from(
        "| plant differs by | scenario | paper laws | robust laws |\n|---|---|---|---|\n",
    );
    let mut failures = Vec::new();
    for case in &cases.case {
        for name in &case.scenarios {
            let off = fly(case, name, false);
            let on = fly(case, name, true);
            let misses = on.misses();
            let _ = writeln!(
                table,
                "| {} | {name} | {} | {}{} |",
                case.name,
                off.cells(),
                on.cells(),
                if misses.is_empty() { "" } else { " **MISS**" }
            );
            if !misses.is_empty() {
                failures.push(format!("{} / {name}: {}", case.name, misses.join(", ")));
            }
        }
    }
    println!("{table}");
    assert!(
        failures.is_empty(),
        "targets missed:\n{}",
        failures.join("\n")
    );
}
