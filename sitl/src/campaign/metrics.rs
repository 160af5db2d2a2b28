//! The metrics of one run and its verdict, from the samples the fly loop logged (at its log rate
//! and at every medium-mode change) and its event texts. Definitions in `docs/campaigns.md`: each
//! sample stands for the time to the next one; everything is computed inside the run's window
//! (a scenario's whole duration; a mission from MISSION_START to disarming or the time limit).

use crate::plant::{medium, VehicleParams};
use crate::scenario::{tilt_rad, Sample};
use firmware_core::flight::MediumMode;

/// What a run has to achieve to succeed.
#[derive(Debug, Clone, PartialEq)]
pub enum Goal {
    /// Be within the final error of this point at the end (step and legs scenarios).
    Reach([f64; 3]),
    /// Fly every surface crossing of the base trajectory and end on its side (sine scenarios).
    FollowCrossings,
    /// Complete the mission and disarm.
    Mission(MissionLog),
}

/// What the in-process ground station saw of a mission.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MissionLog {
    /// MISSION_START accepted [s].
    pub started_s: Option<f64>,
    /// The mission reported complete [s].
    pub completed_s: Option<f64>,
    /// Disarmed after starting [s].
    pub disarmed_s: Option<f64>,
    /// Upload, arming or start refused: (t, why).
    pub setup_failure: Option<(f64, String)>,
    /// The time limit ended the run.
    pub timed_out_s: Option<f64>,
}

/// Thresholds of the verdict and the hold error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rules {
    /// Peak tilt above this fails the run [deg].
    pub max_tilt_deg: f64,
    /// Reach goals: distance at the end [m].
    pub final_error_m: f64,
    /// A still target counts as reached within this [m].
    pub hold_capture_m: f64,
}

/// One run's figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metrics {
    /// From the window's start to completion [s].
    pub time_to_complete_s: Option<f64>,
    /// Each completed surface crossing's duration [s].
    pub crossing_durations_s: Vec<f64>,
    /// Largest tilt of the body z axis from the vertical [deg].
    pub peak_tilt_deg: f64,
    /// Largest distance from a still, reached position target [m].
    pub hold_error_m: Option<f64>,
    /// Time-weighted RMS distance from the position target [m].
    pub tracking_rms_m: Option<f64>,
    /// Deepest point (lowest z) [m].
    pub z_min_m: f64,
    /// Highest point [m].
    pub z_max_m: f64,
    /// Time with a rotor at its speed limit [s].
    pub saturated_s: f64,
    /// Rotor shaft energy, the integral of sum kQ(ks) Omega^3 [J].
    pub energy_j: f64,
}

/// Success, or why not.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The run met its goal with no failure.
    pub success: bool,
    /// Why not (empty on success): `code: detail (t = ... s)`.
    pub failure: String,
}

/// A target that moves less than this from where it stopped [m] ...
const HOLD_MOVE_M: f64 = 0.01;
/// ... for this long [s] is held still (a moving target slows near its turning points, but not
/// for a second).
const HOLD_STILL_S: f64 = 1.0;

/// Texts of the firmware's failsafes (STATUSTEXT, docs/mavlink.md), a geofence breach among
/// them (`Fence breach (boundary): RTL`, whatever FENCE_ACTION does about it).
const FAILSAFE_TEXTS: [&str; 5] = [
    "Link lost",
    "Offboard setpoints lost",
    "Loss of control",
    "Crossing failed",
    "Fence breach",
];

/// The hold error's bookkeeping.
#[derive(Default)]
struct Hold {
    /// Where the target stopped and since when.
    anchor: Option<([f64; 3], f64)>,
    /// Since when the still target is reached, and the largest error since.
    reached: Option<(f64, f64)>,
    /// The last sample of the stretch.
    last_s: f64,
    /// The largest error of the stretches held long enough.
    worst: Option<f64>,
}

impl Hold {
    /// End the current stretch: it counts if it lasted HOLD_STILL_S.
    fn close(&mut self) {
        if let Some((since, e)) = self.reached.take() {
            if self.last_s - since >= HOLD_STILL_S {
                self.worst = Some(self.worst.map_or(e, |w| w.max(e)));
            }
        }
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn finite(s: &Sample) -> bool {
    s.position_enu_m
        .iter()
        .chain(s.euler_rad.iter())
        .chain(s.velocity_enu_m_s.iter())
        .all(|v| v.is_finite())
}

/// Compute the metrics and the verdict. `window` is (start, end) [s]; `plant` the run's plant.
pub fn evaluate(
    samples: &[Sample],
    events: &[(f64, String)],
    window: (f64, f64),
    goal: &Goal,
    plant: &VehicleParams,
    rules: Rules,
) -> (Metrics, Verdict) {
    let w: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.t_s >= window.0 && s.t_s <= window.1)
        .collect();
    let mut m = Metrics {
        z_min_m: f64::INFINITY,
        z_max_m: f64::NEG_INFINITY,
        ..Metrics::default()
    };
    let omega_limit = 0.999 * plant.omega_max_rad_s();
    let (kq_air, kq_water, eps) = (plant.kq_air(), plant.kq_water(), plant.medium.eps_m);
    let mut sq = (0.0, 0.0);
    let mut crossing_start: Option<f64> = None;
    let mut hold = Hold::default();
    let mut first_nonfinite = None;
    let mut first_tilt = None;
    for (k, s) in w.iter().enumerate() {
        let dt = w.get(k + 1).map_or(0.0, |n| n.t_s - s.t_s);
        if !finite(s) {
            first_nonfinite.get_or_insert(s.t_s);
            continue;
        }
        let p = s.position_enu_m;
        m.z_min_m = m.z_min_m.min(p[2]);
        m.z_max_m = m.z_max_m.max(p[2]);
        let tilt = tilt_rad(s.euler_rad).to_degrees();
        m.peak_tilt_deg = m.peak_tilt_deg.max(tilt);
        if tilt > rules.max_tilt_deg {
            first_tilt.get_or_insert((s.t_s, tilt));
        }
        let e = dist(p, s.target_enu_m);
        sq = (sq.0 + e * e * dt, sq.1 + dt);
        if s.rotor_omega_rad_s.iter().any(|w| *w >= omega_limit) {
            m.saturated_s += dt;
        }
        let ks = medium::ks(p[2], eps);
        let kq = (1.0 - ks) * kq_air + ks * kq_water;
        m.energy_j += dt * kq * s.rotor_omega_rad_s.iter().map(|w| w * w * w).sum::<f64>();
        // Crossings: from leaving a steady mode into a critical one to arriving in AIR or WATER.
        match (crossing_start, s.mode) {
            (None, mode) if mode.is_critical() => crossing_start = Some(s.t_s),
            (Some(t0), MediumMode::Air | MediumMode::Water) => {
                m.crossing_durations_s.push(micro(s.t_s - t0));
                crossing_start = None;
            }
            (Some(_), MediumMode::Surface) => crossing_start = None,
            _ => {}
        }
        // Hold: a target still (within 1 cm of where it stopped, for HOLD_STILL_S), reached, and
        // held for HOLD_STILL_S; the largest error of such a stretch counts.
        let steady = matches!(s.mode, MediumMode::Air | MediumMode::Water);
        let t = s.target_enu_m;
        if !steady || hold.anchor.is_none_or(|(a, _)| dist(a, t) > HOLD_MOVE_M) {
            hold.close();
            hold.anchor = Some((t, s.t_s));
        }
        let still = hold
            .anchor
            .is_some_and(|(_, since)| s.t_s - since >= HOLD_STILL_S);
        if steady && still {
            if hold.reached.is_none() && e <= rules.hold_capture_m {
                hold.reached = Some((s.t_s, e));
            }
            if let Some((since, worst)) = hold.reached {
                hold.reached = Some((since, worst.max(e)));
                hold.last_s = s.t_s;
            }
        }
    }
    if m.z_min_m > m.z_max_m {
        (m.z_min_m, m.z_max_m) = (f64::NAN, f64::NAN);
    }
    m.tracking_rms_m = (sq.1 > 0.0).then(|| (sq.0 / sq.1).sqrt());
    hold.close();
    m.hold_error_m = hold.worst;

    // Hard failures, earliest first.
    let mut hard: Vec<(f64, String)> = Vec::new();
    if let Some(t) = first_nonfinite {
        hard.push((t, "non-finite: state not finite".into()));
    }
    if let Some((t, tilt)) = first_tilt {
        hard.push((
            t,
            format!(
                "tilt-limit: tilt {tilt:.1} deg > {:.1} deg",
                rules.max_tilt_deg
            ),
        ));
    }
    let in_window = |t: f64| t >= window.0 && t <= window.1;
    for (t, text) in events.iter().filter(|(t, _)| in_window(*t)) {
        if text.starts_with("Mode ") && text.ends_with("-> SURFACE: timeout") {
            hard.push((*t, format!("crossing-timeout: {text}")));
        } else if FAILSAFE_TEXTS.iter().any(|f| text.starts_with(f)) {
            hard.push((*t, format!("failsafe: {text}")));
        }
    }
    if let Goal::Mission(log) = goal {
        if let Some((t, why)) = &log.setup_failure {
            hard.push((*t, format!("setup: {why}")));
        }
    }
    hard.sort_by(|a, b| a.0.total_cmp(&b.0));
    let fail = |t: f64, s: &str| Verdict {
        success: false,
        failure: format!("{s} (t = {t:.3} s)"),
    };
    if let Some((t, why)) = hard.first() {
        return (m, fail(*t, why));
    }
    // The goal.
    let last = w.last();
    let end_t = last.map_or(window.1, |s| s.t_s);
    let ended = match last {
        Some(l) => format!(
            "ended in {} at z = {:.2} m",
            l.mode.name(),
            l.position_enu_m[2]
        ),
        None => "no samples".to_string(),
    };
    let not_done: Result<f64, String> = match goal {
        Goal::Reach(target) => {
            let inside = |s: &&Sample| dist(s.position_enu_m, *target) <= rules.final_error_m;
            match last {
                Some(l) if inside(l) => {
                    let first_in = w.iter().rposition(|s| !inside(s)).map_or(0, |i| i + 1);
                    Ok(w[first_in].t_s - window.0)
                }
                Some(l) => Err(format!(
                    "not-completed: final error {:.3} m > {:.3} m",
                    dist(l.position_enu_m, *target),
                    rules.final_error_m
                )),
                None => Err("not-completed: no samples".into()),
            }
        }
        Goal::FollowCrossings => {
            let side = |z: f64| z > 0.0;
            let base: Vec<bool> = w
                .iter()
                .filter(|s| s.ideal_enu_m[2] != 0.0)
                .map(|s| side(s.ideal_enu_m[2]))
                .collect();
            let wanted = base.windows(2).filter(|p| p[0] != p[1]).count();
            let ends_air = base.last().copied().unwrap_or(true);
            let end_ok = last.map(|s| s.mode)
                == Some(if ends_air {
                    MediumMode::Air
                } else {
                    MediumMode::Water
                });
            let done = m.crossing_durations_s.len();
            if done >= wanted && end_ok {
                // The end of the last crossing (the start of the window if none was needed).
                Ok(crossing_ends(&w).last().copied().unwrap_or(window.0) - window.0)
            } else {
                Err(format!(
                    "not-completed: {done} of {wanted} crossings; {ended}"
                ))
            }
        }
        Goal::Mission(log) => match (log.started_s, log.completed_s, log.disarmed_s) {
            (Some(t0), Some(_), Some(t1)) => Ok(t1 - t0),
            _ => Err(match log.timed_out_s {
                Some(t) => {
                    format!("timeout: mission not complete and disarmed after {t:.1} s; {ended}")
                }
                None => format!("not-completed: mission not complete; {ended}"),
            }),
        },
    };
    match not_done {
        Ok(t) => {
            m.time_to_complete_s = Some(micro(t));
            (
                m,
                Verdict {
                    success: true,
                    failure: String::new(),
                },
            )
        }
        Err(why) => {
            // A refused crossing explains a run that did not get there when no crossing was
            // completed after it (an earlier refusal was retried successfully).
            let after = crossing_ends(&w)
                .last()
                .copied()
                .unwrap_or(f64::NEG_INFINITY);
            let refused = events
                .iter()
                .rev()
                .find(|(t, e)| in_window(*t) && *t > after && is_refusal(e));
            let v = match refused {
                Some((t, e)) => fail(*t, &format!("crossing-refused: {e}; {why}")),
                None => fail(end_t, &why),
            };
            (m, v)
        }
    }
}

/// A difference of simulated times, to the microsecond (times are whole steps; this drops the
/// rounding noise of the subtraction).
/// A mode event that held a crossing back: a refusal, or a wait for level that may have ended
/// in the timeout (the firmware's `ModeEvent::Refused` texts).
fn is_refusal(event: &str) -> bool {
    event.starts_with("Crossing refused") || event.ends_with("waiting for level")
}

fn micro(dt_s: f64) -> f64 {
    (dt_s * 1e6).round() / 1e6
}

fn crossing_ends(w: &[&Sample]) -> Vec<f64> {
    let mut out = Vec::new();
    let mut inside = false;
    for s in w {
        if s.mode.is_critical() {
            inside = true;
        } else if inside && matches!(s.mode, MediumMode::Air | MediumMode::Water) {
            out.push(s.t_s);
            inside = false;
        } else if s.mode == MediumMode::Surface {
            inside = false;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t: f64, mode: MediumMode, p: [f64; 3], target: [f64; 3]) -> Sample {
        Sample {
            t_s: t,
            mode,
            position_enu_m: p,
            velocity_enu_m_s: [0.0; 3],
            euler_rad: [0.0; 3],
            rates_body_rad_s: [0.0; 3],
            setpoint_enu_m: target,
            ideal_enu_m: target,
            target_enu_m: target,
            attitude_sp_rad: [0.0; 3],
            effort: [0.0; 4],
            rotor_omega_rad_s: [100.0; 4],
            arm_angle_rad: 0.0,
            arm_cmd_rad: 0.0,
            ks: 0.0,
        }
    }

    const RULES: Rules = Rules {
        max_tilt_deg: 60.0,
        final_error_m: 0.1,
        hold_capture_m: 0.1,
    };

    #[test]
    fn reach_metrics_hold_and_tracking() {
        use MediumMode::*;
        let t = [0.0, 0.0, 5.0];
        let s = [
            at(0.0, Air, [0.0, 0.0, 4.0], t),
            at(1.0, Air, [0.0, 0.0, 4.95], t), // still for 1 s and reached: hold starts
            at(2.0, Air, [0.0, 0.0, 5.2], t),  // strays 0.2
            at(3.0, Air, [0.0, 0.0, 5.05], t),
            at(4.0, Air, [0.0, 0.0, 5.0], t),
        ];
        let p = VehicleParams::chen2019();
        let (m, v) = evaluate(&s, &[], (0.0, 4.0), &Goal::Reach(t), &p, RULES);
        assert!(v.success, "{v:?}");
        assert_eq!(m.time_to_complete_s, Some(3.0));
        assert!((m.hold_error_m.unwrap() - 0.2).abs() < 1e-12);
        // RMS over 4 s of 1, 0.05, 0.2, 0.05 (each for 1 s).
        let rms = ((1.0 + 0.0025 + 0.04 + 0.0025) / 4.0f64).sqrt();
        assert!((m.tracking_rms_m.unwrap() - rms).abs() < 1e-12);
        assert_eq!((m.z_min_m, m.z_max_m), (4.0, 5.2));
        // Shaft energy: 4 rotors at 100 rad/s, in air, for 4 s.
        assert!((m.energy_j - 4.0 * 4.0 * p.kq_air() * 1e6).abs() < 1e-9);
        assert_eq!(m.saturated_s, 0.0);
        // A target moving 5 mm per 10 ms sample never holds, however close the vehicle is.
        let moving: Vec<Sample> = (0..300)
            .map(|k| {
                let p = [k as f64 * 0.005, 0.0, 5.0];
                at(k as f64 * 0.01, Air, p, p)
            })
            .collect();
        let (m2, _) = evaluate(&moving, &[], (0.0, 3.0), &Goal::Reach(t), &p, RULES);
        assert_eq!(m2.hold_error_m, None);
        assert_eq!(m2.tracking_rms_m, Some(0.0));
        // Not there at the end: fails, saying how far.
        let (_, v) = evaluate(&s[..3], &[], (0.0, 4.0), &Goal::Reach(t), &p, RULES);
        assert!(
            v.failure.starts_with("not-completed: final error 0.200 m"),
            "{v:?}"
        );
    }

    #[test]
    fn crossings_timeouts_and_refusals() {
        use MediumMode::*;
        let t = [0.0, 0.0, -1.0];
        let mut s = vec![
            at(0.0, Air, [0.0; 3], t),
            at(1.0, EntryDecel, [0.0; 3], t),
            at(2.0, EntryFlip, [0.0; 3], t),
            at(3.5, Water, [0.0, 0.0, -1.0], t),
        ];
        let p = VehicleParams::chen2019();
        let (m, v) = evaluate(&s, &[], (0.0, 3.5), &Goal::Reach(t), &p, RULES);
        assert!(v.success);
        assert_eq!(m.crossing_durations_s, vec![2.5]);
        let ev = vec![(2.0, "Mode ENTRY_FLIP -> SURFACE: timeout".to_string())];
        let (_, v) = evaluate(&s, &ev, (0.0, 3.5), &Goal::Reach(t), &p, RULES);
        assert_eq!(
            v.failure,
            "crossing-timeout: Mode ENTRY_FLIP -> SURFACE: timeout (t = 2.000 s)"
        );
        // A refusal retried successfully does not explain a miss at the end.
        let ev = vec![(0.5, "Crossing in AIR: waiting for level".to_string())];
        let far = Goal::Reach([5.0, 0.0, -1.0]);
        let (_, v) = evaluate(&s, &ev, (0.0, 3.5), &far, &p, RULES);
        assert!(v.failure.starts_with("not-completed: final error"), "{v:?}");
        s.truncate(1);
        let (_, v) = evaluate(&s, &ev, (0.0, 3.5), &Goal::Reach(t), &p, RULES);
        assert!(
            v.failure
                .starts_with("crossing-refused: Crossing in AIR: waiting for level"),
            "{v:?}"
        );
        // Non-finite and tilt.
        let mut bad = at(1.0, Air, [f64::NAN, 0.0, 0.0], t);
        let (_, v) = evaluate(&[s[0], bad], &[], (0.0, 3.5), &Goal::Reach(t), &p, RULES);
        assert!(v.failure.starts_with("non-finite"), "{v:?}");
        bad.position_enu_m = [0.0; 3];
        bad.euler_rad = [1.2, 0.0, 0.0];
        let (m, v) = evaluate(&[s[0], bad], &[], (0.0, 3.5), &Goal::Reach(t), &p, RULES);
        assert!(v.failure.starts_with("tilt-limit: tilt 68.8 deg"), "{v:?}");
        // A geofence breach is a failsafe; the vehicle's "inside again" is not.
        let ev = vec![
            (1.5, "Fence breach (boundary): RTL".to_string()),
            (2.5, "Fence: inside again".to_string()),
        ];
        let (_, v) = evaluate(&s, &ev, (0.0, 3.5), &Goal::Reach(t), &p, RULES);
        assert_eq!(
            v.failure,
            "failsafe: Fence breach (boundary): RTL (t = 1.500 s)"
        );
        assert!((m.peak_tilt_deg - 1.2f64.to_degrees()).abs() < 1e-9);
    }
}
