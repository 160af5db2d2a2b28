//! Mission-length legs in closed loop (simulated time): 20 m legs under water at 3-5 m depth and
//! 30 m legs in air, with fixed far targets and with the navigator's moving target (position +
//! velocity feed-forward at NAV_WATER_SPD / NAV_CRUISE_SPD). The reported failure: 4 m (here up
//! to 17.7 m) past a waypoint with the pitch pinned at LIM_TILT_W. Bounds and their reasons are
//! in docs/reproduction.md ("Long legs").

use firmware_core::params::{Param, ParamStore};
use sitl::plant::VehicleParams;
use sitl::scenario::{run, LegSummary, Run, RunOptions, Scenario, Trajectory};

/// Fly `name` with the trajectory's and the start's yaw set to `yaw_rad` (None: as in the file)
/// and the firmware parameter overrides `params`.
fn fly(name: &str, yaw_rad: Option<f64>, params: &[(&str, f64)]) -> Run {
    let mut sc = Scenario::bundled(name).unwrap();
    if let Some(y) = yaw_rad {
        sc.start_euler_rad[2] = y;
        if let Trajectory::Legs { yaw_rad, .. } = &mut sc.trajectory {
            *yaw_rad = y;
        }
    }
    for (k, v) in params {
        sc.params.insert(k.to_string(), *v);
    }
    run(
        &sc,
        &VehicleParams::chen2019(),
        RunOptions {
            record: true,
            progress: false,
        },
    )
    .unwrap()
}

fn p(param: Param) -> f64 {
    f64::from(ParamStore::new().get(param))
}

fn horizontal_length_m(l: &LegSummary) -> f64 {
    ((l.to_enu_m[0] - l.from_enu_m[0]).powi(2) + (l.to_enu_m[1] - l.from_enu_m[1]).powi(2)).sqrt()
}

/// Largest distance from the moving target over [start + 5 s, arrival): steady tracking.
fn cruise_lag_m(r: &Run, l: &LegSummary) -> f64 {
    r.samples
        .iter()
        .filter(|s| s.t_s >= l.start_s + 5.0 && s.t_s < l.arrive_s)
        .map(|s| {
            (0..3)
                .map(|i| (s.position_enu_m[i] - s.ideal_enu_m[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max)
}

#[test]
fn water_long_legs_with_fixed_targets_arrive_at_the_speed_limit_without_overshoot() {
    let v_max = p(Param::LIM_VXY_W);
    let tilt_max = p(Param::LIM_TILT_W);
    for yaw in [None, Some(0.0)] {
        let r = fly("water-long-leg", yaw, &[]);
        assert_eq!(r.summary.legs.len(), 3);
        for (i, l) in r.summary.legs.iter().enumerate() {
            let tag = format!("yaw {yaw:?} leg {i}: {l:?}");
            assert!(l.overshoot_m <= 0.1, "{tag}");
            assert!(l.cross_track_m <= 0.3, "{tag}");
            // travel at the speed limit, plus 3 s to speed up and for the last metre
            let due = l.start_s + horizontal_length_m(l) / v_max + 3.0;
            let settled = l.settled_s.unwrap_or(f64::INFINITY);
            assert!(
                settled <= due,
                "{tag}: settled {settled:.2} s, due {due:.2} s"
            );
            assert!(
                l.peak_tilt_rad <= tilt_max - 0.03,
                "{tag}: tilt at the limit"
            );
            assert!(l.peak_speed_xy_m_s <= 1.1 * v_max, "{tag}");
        }
    }
}

#[test]
fn water_long_legs_with_the_navigators_moving_target_track_it_and_stop_on_the_waypoint() {
    let tilt_max = p(Param::LIM_TILT_W);
    for yaw in [None, Some(0.0)] {
        let r = fly("water-long-leg-nav", yaw, &[]);
        assert_eq!(r.summary.legs.len(), 3);
        for (i, l) in r.summary.legs.iter().enumerate() {
            let tag = format!("yaw {yaw:?} leg {i}: {l:?}");
            // the moving target stops dead (0.5 m/s -> 0): braking takes a quarter metre
            assert!(l.overshoot_m <= 0.4, "{tag}");
            assert!(l.lag_m <= 0.4, "{tag}");
            assert!(
                cruise_lag_m(&r, l) <= 0.02,
                "{tag}: cruise lag {:.3}",
                cruise_lag_m(&r, l)
            );
            assert!(l.cross_track_m <= 0.1, "{tag}");
            let settled = l.settled_s.unwrap_or(f64::INFINITY);
            assert!(settled <= l.arrive_s + 3.0, "{tag}: settled {settled:.2} s");
            assert!(
                l.peak_tilt_rad <= tilt_max - 0.03,
                "{tag}: tilt at the limit"
            );
        }
    }
}

#[test]
fn water_long_legs_converge_with_a_drag_model_50_percent_off() {
    // The controller's Cd (VEH_CD_W) against the plant's 0.9: an overestimate must not turn the
    // drag compensation into a runaway, an underestimate must still get there.
    for cd in [0.45, 1.35] {
        for name in ["water-long-leg", "water-long-leg-nav"] {
            let r = fly(name, None, &[("VEH_CD_W", cd)]);
            for (i, l) in r.summary.legs.iter().enumerate() {
                let tag = format!("{name} Cd {cd} leg {i}: {l:?}");
                assert!(l.overshoot_m <= 0.5, "{tag}");
                assert!(l.cross_track_m <= 0.5, "{tag}");
                // settled before the next leg starts (15 s after the moving target arrives)
                let settled = l.settled_s.unwrap_or(f64::INFINITY);
                assert!(settled <= l.arrive_s + 14.0, "{tag}");
                assert!(l.final_error_m <= 0.05, "{tag}");
            }
        }
    }
}

#[test]
fn air_long_legs_at_cruise_speed_track_the_moving_target() {
    let tilt_max = p(Param::LIM_TILT_A);
    let r = fly("air-long-leg", None, &[]);
    assert_eq!(r.summary.legs.len(), 2);
    for (i, l) in r.summary.legs.iter().enumerate() {
        let tag = format!("leg {i}: {l:?}");
        assert!(l.overshoot_m <= 0.4, "{tag}");
        assert!(l.lag_m <= 0.4, "{tag}");
        assert!(
            cruise_lag_m(&r, l) <= 0.02,
            "{tag}: cruise lag {:.3}",
            cruise_lag_m(&r, l)
        );
        assert!(l.cross_track_m <= 0.1, "{tag}");
        let settled = l.settled_s.unwrap_or(f64::INFINITY);
        assert!(settled <= l.arrive_s + 2.0, "{tag}: settled {settled:.2} s");
        assert!(l.peak_tilt_rad < tilt_max, "{tag}");
    }
}
