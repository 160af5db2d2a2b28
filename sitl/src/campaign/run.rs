//! One run of a campaign: draw, fly (the scenario fly loop, or the mission flown by the
//! firmware), evaluate. The same function serves the campaign, `--rerun` and the tests, so a
//! rerun computes exactly the campaign's row; only the sinks differ.

use std::panic::AssertUnwindSafe;

use nalgebra::Vector3;

use super::file::{Base, Campaign};
use super::metrics::{self, Goal, Metrics, Rules, Verdict};
use super::mission_fly;
use crate::plant::{floating_altitude_m, PlantState, VehicleParams};
use crate::scenario::{self, RunOptions, Sample, Trajectory};
use crate::sim::state_csv::StateCsv;

/// A run's row: what was drawn, the verdict, the metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Run index.
    pub run: u64,
    /// The drawn numbers, in column order.
    pub values: Vec<f64>,
    /// Success or why not.
    pub verdict: Verdict,
    /// The figures.
    pub metrics: Metrics,
    /// Simulated time flown [s].
    pub simulated_s: f64,
}

/// What a fly loop hands to the evaluation.
struct Flown {
    samples: Vec<Sample>,
    events: Vec<(f64, String)>,
    /// (start, end) of the evaluated window [s].
    window: (f64, f64),
    goal: Goal,
    simulated_s: f64,
    /// The reference path for the plots [m].
    path_enu_m: Vec<[f64; 3]>,
}

/// What a rerun keeps to plot.
#[derive(Debug, Clone)]
pub struct Trace {
    /// Logged samples.
    pub samples: Vec<Sample>,
    /// Event texts.
    pub events: Vec<(f64, String)>,
    /// The reference path [m], ENU.
    pub path_enu_m: Vec<[f64; 3]>,
    /// m g [N].
    pub weight_n: f64,
    /// The run's half-thickness eps of the transition layer [m] (its vehicle parameters).
    pub layer_eps_m: f64,
}

impl Campaign {
    /// Fly run `run`; `csv`, if given, gets the run's state CSV; `keep` returns the samples.
    /// Never panics and never fails: anything that goes wrong is the run's failure.
    pub fn fly_run<W: std::io::Write>(
        &self,
        run: u64,
        csv: Option<&mut StateCsv<W>>,
        keep: bool,
    ) -> (RunResult, Option<Trace>) {
        let draw = self.draw(run);
        let failed = |why: String| RunResult {
            run,
            values: draw.values.clone(),
            verdict: Verdict {
                success: false,
                failure: why,
            },
            metrics: Metrics {
                z_min_m: f64::NAN,
                z_max_m: f64::NAN,
                ..Metrics::default()
            },
            simulated_s: 0.0,
        };
        let setup = match &draw.setup {
            Ok(s) => s,
            Err(why) => return (failed(format!("invalid-draw: {why}")), None),
        };
        let flown = std::panic::catch_unwind(AssertUnwindSafe(|| self.fly_setup(setup, csv, keep)));
        match flown {
            Ok(Ok(Flown {
                samples,
                events,
                window,
                goal,
                simulated_s,
                path_enu_m,
            })) => {
                let rules = Rules {
                    max_tilt_deg: self.max_tilt_deg,
                    final_error_m: self.final_error_m,
                    hold_capture_m: self.hold_capture_m,
                };
                let (metrics, verdict) =
                    metrics::evaluate(&samples, &events, window, &goal, &setup.vehicle, rules);
                let weight_n = setup.vehicle.vehicle.mass_kg * setup.vehicle.medium.gravity_m_s2;
                let result = RunResult {
                    run,
                    values: draw.values.clone(),
                    verdict,
                    metrics,
                    simulated_s,
                };
                let trace = keep.then_some(Trace {
                    samples,
                    events,
                    path_enu_m,
                    weight_n,
                    layer_eps_m: setup.vehicle.medium.eps_m,
                });
                (result, trace)
            }
            Ok(Err(e)) => (failed(format!("error: {e:#}")), None),
            Err(p) => {
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                (failed(format!("panic: {msg}")), None)
            }
        }
    }

    fn fly_setup<W: std::io::Write>(
        &self,
        setup: &super::draw::RunSetup,
        csv: Option<&mut StateCsv<W>>,
        keep: bool,
    ) -> anyhow::Result<Flown> {
        match &self.base {
            Base::Scenario(base) => {
                let mut sc = (**base).clone();
                if let Some(p) = setup.start_position_enu_m {
                    sc.start_position_enu_m = p;
                }
                if let Some(e) = setup.start_euler_rad {
                    sc.start_euler_rad = e;
                }
                let opts = RunOptions {
                    record: true,
                    progress: false,
                };
                let table = self.setpoints.as_deref();
                let run = scenario::fly(&sc, &setup.vehicle, &setup.firmware, opts, csv, table)?;
                let goal = match &sc.trajectory {
                    Trajectory::Step { target_enu_m, .. } => Goal::Reach(*target_enu_m),
                    Trajectory::Legs {
                        waypoints_enu_m, ..
                    } => Goal::Reach(waypoints_enu_m.last().copied().unwrap_or_default()),
                    Trajectory::Sine { .. } => Goal::FollowCrossings,
                };
                let path_enu_m = if keep {
                    scenario::command::plot_series(&run).ideal_path_enu_m
                } else {
                    Vec::new()
                };
                Ok(Flown {
                    samples: run.samples,
                    events: run.events,
                    window: (0.0, sc.duration_s),
                    goal,
                    simulated_s: sc.duration_s,
                    path_enu_m,
                })
            }
            Base::Mission(m) => {
                let start = mission_start(&setup.vehicle, setup);
                let r = mission_fly::fly(
                    m,
                    &setup.vehicle,
                    &setup.firmware,
                    start,
                    (self.time_limit_s, self.log_rate_hz),
                    true,
                    csv,
                )?;
                let window = (
                    r.log.started_s.unwrap_or(0.0),
                    r.log.disarmed_s.unwrap_or(r.simulated_s),
                );
                Ok(Flown {
                    samples: r.samples,
                    events: r.events,
                    window,
                    goal: Goal::Mission(r.log),
                    simulated_s: r.simulated_s,
                    path_enu_m: m.path_enu_m(),
                })
            }
        }
    }
}

/// A mission starts floating at home (`sitl run`'s start), shifted and turned by the draw.
fn mission_start(v: &VehicleParams, s: &super::draw::RunSetup) -> PlantState {
    let p = s.start_position_enu_m.unwrap_or([0.0; 3]);
    let e = s.start_euler_rad.unwrap_or([0.0; 3]);
    PlantState::at_rest(Vector3::new(p[0], p[1], floating_altitude_m(v)), e)
}
