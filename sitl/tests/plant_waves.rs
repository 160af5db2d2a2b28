//! A real sea (`shared/spec/waves.md`): the checks of its section 5, the spectrum's draw, and the
//! refusal of bad `[surface]` / `[immersion]` input (issue 17 points 1 and 6).

use std::f64::consts::TAU;

use nalgebra::Vector3;
use sitl::plant::surface::{draw_spectrum, jonswap, Sea, SpectrumSpec, WaveComponent};
use sitl::plant::{ParamSources, Plant, PlantInput, PlantState, VehicleParams};
use sitl::scenario::{run_to_csv, RunOptions, Scenario};
use sitl::sim::state_csv::StateCsv;

fn with(sets: &[&str]) -> VehicleParams {
    VehicleParams::load(ParamSources {
        sets: sets.iter().map(|s| s.to_string()).collect(),
        ..ParamSources::default()
    })
    .unwrap()
}

fn elements() -> VehicleParams {
    with(&["immersion.model=\"elements\""])
}

/// The scenario's CSV rows, each cut to the first `cols` columns (the trajectory, the commands,
/// the firmware's view; the sea's columns come after them).
fn scenario_rows(name: &str, p: &VehicleParams, cols: usize) -> Vec<String> {
    let sc = Scenario::bundled(name).unwrap();
    let mut csv = StateCsv::new(Vec::new()).unwrap();
    let opts = RunOptions {
        record: true,
        progress: false,
    };
    run_to_csv(&sc, p, opts, &mut csv).unwrap();
    String::from_utf8(csv.into_inner().unwrap())
        .unwrap()
        .lines()
        .map(|l| l.split(',').take(cols).collect::<Vec<_>>().join(","))
        .collect()
}

#[test]
fn check2_one_component_of_amplitude_zero_flies_the_flat_trajectory() {
    // GIVEN the cross-medium scenario on flat water and on one wave of amplitude 0
    let cols = StateCsv::<Vec<u8>>::columns().len();
    let flat = scenario_rows("cross-medium", &VehicleParams::chen2019(), cols);
    let zero = with(&[
        "surface.model=\"components\"",
        "surface.components=[{ amplitude_m = 0.0, period_s = 3.0, direction_deg = 30.0, phase_deg = 10.0 }]",
    ]);
    assert_eq!(zero.surface.resolve(1).len(), 1);
    // THEN every row of today's columns is the same, byte for byte
    let calm = scenario_rows("cross-medium", &zero, cols);
    assert_eq!(flat.len(), calm.len());
    for (i, (a, b)) in flat.iter().zip(&calm).enumerate() {
        assert_eq!(a, b, "row {i}");
    }
    // and a real wave does change it (the comparison can fail)
    let wave = with(&[
        "surface.model=\"components\"",
        "surface.components=[{ amplitude_m = 0.1, period_s = 3.0, direction_deg = 0.0, phase_deg = 0.0 }]",
    ]);
    assert_ne!(flat, scenario_rows("cross-medium", &wave, cols));
}

fn plant_at(p: &VehicleParams, z: f64, euler: [f64; 3], omega: f64) -> Plant {
    let mut s = PlantState::at_rest(Vector3::new(0.3, -0.2, z), euler);
    s.rotor_omega_rad_s = [omega, 0.9 * omega, 1.1 * omega, omega];
    s.velocity_body_m_s = Vector3::new(0.2, -0.1, 0.3);
    s.rates_body_rad_s = Vector3::new(0.1, 0.05, -0.2);
    Plant::new(p.clone(), s)
}

#[test]
fn check3_elements_on_calm_water_with_centred_pods_are_the_vehicle_model() {
    // GIVEN buoyancy_z = 0 and e_r = eps, level, flat calm water
    let vehicle = with(&["vehicle.buoyancy_z_m=0.0"]);
    let elem = with(&[
        "vehicle.buoyancy_z_m=0.0",
        "immersion.model=\"elements\"",
        "immersion.rotor_half_thickness_m=0.25",
    ]);
    for z in [1.0, 0.2, 0.1, 0.0, -0.05, -0.2, -1.0] {
        for omega in [0.0, 300.0] {
            let a = plant_at(&vehicle, z, [0.0, 0.0, 0.4], omega).loads();
            let b = plant_at(&elem, z, [0.0, 0.0, 0.4], omega).loads();
            // THEN the same forces, and the same moments less the waterplane's
            let df = (a.forces.total() - b.forces.total()).norm();
            let dm = (a.moments.total() - a.moments.waterplane - b.moments.total()).norm();
            assert!(df < 1e-12 && dm < 1e-12, "z {z} omega {omega}: {df} {dm}");
            assert!((a.ks - b.ks).abs() < 1e-15);
            assert_eq!(b.moments.waterplane, Vector3::zeros());
        }
    }
}

#[test]
fn check4_elements_float_level_with_the_pods_stiffness() {
    // GIVEN Table A1 with elements, at rest where 4 ks_i V_p rho_w = m (pods at d = -0.05)
    let p = elements();
    let z0 = -0.05 - p.vehicle.buoyancy_z_m;
    assert!((z0 + 0.03).abs() < 1e-12);
    let mut plant = Plant::new(
        p.clone(),
        PlantState::at_rest(Vector3::new(0.0, 0.0, z0), [0.0; 3]),
    );
    // THEN no net load there
    let l = plant.loads();
    assert!(l.forces.total().norm() < 1e-12, "{:?}", l.forces.total());
    assert!(l.moments.total().norm() < 1e-12);
    // and it stays: 20 s later still at -0.03 m, level
    for _ in 0..20_000 {
        plant.step(&PlantInput::default());
    }
    let s = plant.state();
    assert!(
        (s.position_enu_m.z - z0).abs() < 1e-9,
        "{}",
        s.position_enu_m.z
    );
    assert!(s.euler_rad()[0].abs() < 1e-12 && s.euler_rad()[1].abs() < 1e-12);
    // AND its roll and pitch stiffness is 0.708 - 0.235 = 0.473 N m/rad +- 2 %
    for (axis, e) in [(0usize, [0.01, 0.0, 0.0]), (1, [0.0, 0.01, 0.0])] {
        let m = Plant::new(
            p.clone(),
            PlantState::at_rest(Vector3::new(0.0, 0.0, z0), e),
        )
        .loads()
        .moments
        .total()[axis];
        let k = -m / 0.01;
        assert!((k - 0.473).abs() < 0.02 * 0.473, "axis {axis}: {k}");
    }
}

/// Heave amplitude and phase lag [deg] of a floating vehicle (rotors stopped) in one wave,
/// fitted over periods 3..6 against eta at the vehicle.
fn heave_in(p: &VehicleParams, period_s: f64, a_m: f64) -> (f64, f64) {
    let p = {
        let mut p = p.clone();
        p.surface.model = "components".into();
        p.surface.components = vec![sitl::plant::params::ComponentParams {
            amplitude_m: a_m,
            period_s,
            direction_deg: 0.0,
            phase_deg: 0.0,
        }];
        p
    };
    let z0 = sitl::plant::floating_altitude_m(&p);
    let mut plant = Plant::new(
        p.clone(),
        PlantState::at_rest(Vector3::new(0.0, 0.0, z0), [0.0; 3]),
    );
    let w = TAU / period_s;
    let dt = p.integration.dt_s;
    let n = (period_s / dt).round() as usize;
    let (mut c, mut s, mut cnt) = (0.0, 0.0, 0.0);
    let mut zsum = 0.0;
    for k in 0..6 * n {
        plant.step(&PlantInput::default());
        if k >= 3 * n {
            let st = plant.state();
            // fit z - mean against eta's own cos(w t) at the CG's x, y
            let t = st.t_s;
            let th = w * w / p.medium.gravity_m_s2 * st.position_enu_m.x - w * t;
            c += st.position_enu_m.z * th.cos();
            s += st.position_enu_m.z * th.sin();
            zsum += st.position_enu_m.z;
            cnt += 1.0;
        }
    }
    let _ = zsum;
    let amp = 2.0 * (c * c + s * s).sqrt() / cnt;
    let lag_deg = s.atan2(c).to_degrees();
    (amp, lag_deg)
}

#[test]
fn check5_a_floating_vehicle_heaves_with_the_surface() {
    let p = VehicleParams::chen2019();
    let (amp, lag) = heave_in(&p, 6.0, 0.1);
    assert!((amp - 0.1).abs() < 0.01, "long wave: amplitude {amp}");
    assert!(lag.abs() < 15.0, "long wave: phase {lag} deg");
    let (amp, lag) = heave_in(&p, 2.0, 0.1);
    eprintln!("short wave: amplitude {amp} phase {lag}");
    assert!((amp / 0.1 - 1.04).abs() < 0.05 * 1.04, "short wave: {amp}");
}

#[test]
fn check6_a_rotor_disc_on_the_surface_has_half_a_share_and_the_mean_thrust() {
    // GIVEN elements, level, the CG (and so every rotor disc, at z = 0 in the body) at z = 0
    let p = elements();
    let omega = 400.0;
    let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, 0.0), [0.0; 3]);
    s.rotor_omega_rad_s = [omega; 4];
    let plant = Plant::new(p.clone(), s);
    let r = plant.sea_report().unwrap();
    assert_eq!(r.kr, Some([0.5; 4]));
    // THEN each rotor's thrust is the mean of its air and water thrust at that speed
    let u1 = plant.loads().effort[0];
    let mean = 0.5 * (p.kt_air() + p.kt_water()) * omega * omega;
    assert!((u1 / 4.0 - mean).abs() < 1e-12 * mean, "{u1} {mean}");
}

#[test]
fn check7_deep_below_the_surface_the_waves_fade() {
    let spec = SpectrumSpec {
        hs_m: 1.0,
        tp_s: 4.0,
        gamma: 3.3,
        direction_rad: 0.0,
        spreading_s: 5.0,
        n_components: 32,
        w_min_factor: 0.5,
        w_max_factor: 3.0,
    };
    let comps = draw_spectrum(&spec, 3);
    let sea = Sea::new(&comps, 9.81);
    let depth = -3.0 / sea.k_min() - 0.5;
    let su: f64 = comps.iter().map(|c| c.omega_rad_s * c.amplitude_m).sum();
    let sa: f64 = comps
        .iter()
        .map(|c| c.omega_rad_s.powi(2) * c.amplitude_m)
        .sum();
    let mut scratch = sea.scratch();
    for t in [0.0, 1.3, 7.7] {
        let s = sea.sample(&Vector3::new(1.0, 2.0, depth), t, false, 0.0, &mut scratch);
        assert!(s.velocity_enu_m_s.norm() <= (-3.0f64).exp() * su * 3f64.sqrt());
        assert!(s.velocity_enu_m_s.x.abs() <= (-3.0f64).exp() * su);
        assert!(s.accel_enu_m_s2.z.abs() <= (-3.0f64).exp() * sa);
    }
    // and the forces on a vehicle there equal today's up to the residual motion's drag and
    // inertia: with the rotors stopped and at rest, within (rho V + m_u) |a_w| + drag
    let mut p = VehicleParams::chen2019();
    let flat = plant_at(&p, depth, [0.0; 3], 0.0).loads();
    p.surface.model = "spectrum".into();
    p.surface.hs_m = 1.0;
    p.surface.tp_s = 4.0;
    p.environment.seed = 3;
    let deep = plant_at(&p, depth, [0.0; 3], 0.0).loads();
    let bound = (2.0 + 1.0) * (-3.0f64).exp() * sa * 3f64.sqrt() + 0.5 * 1000.0 * 0.9 * 0.042 * 0.5;
    let d = (flat.forces.total() - deep.forces.total()).norm();
    assert!(d < bound, "{d} {bound}");
    assert_eq!(flat.forces.buoyancy, deep.forces.buoyancy);
}

#[test]
fn the_spectrum_draw_has_the_band_energy_and_its_scatter() {
    // spec section 1: the mean over seeds of sum A^2 / 2 is the integral of S over the band
    // (0.992 m0 with the defaults); one draw scatters by 5.3 % at N = 32; the largest A_j lies
    // within one bin of wp
    let spec = SpectrumSpec {
        hs_m: 0.3,
        tp_s: 3.0,
        gamma: 3.3,
        direction_rad: 0.0,
        spreading_s: 5.0,
        n_components: 32,
        w_min_factor: 0.5,
        w_max_factor: 3.0,
    };
    let m0 = spec.hs_m * spec.hs_m / 16.0;
    let wp = TAU / spec.tp_s;
    let (lo, hi) = (0.5 * wp, 3.0 * wp);
    let n = 200_000;
    let band: f64 = (0..n)
        .map(|i| {
            let w = lo + (i as f64 + 0.5) * (hi - lo) / n as f64;
            jonswap(w, spec.hs_m, spec.tp_s, spec.gamma) * (hi - lo) / n as f64
        })
        .sum();
    assert!((band / m0 - 0.992).abs() < 0.002, "{}", band / m0);
    let dw = (hi - lo) / 32.0;
    let seeds = 400;
    let energies: Vec<f64> = (0..seeds)
        .map(|seed| {
            let c = draw_spectrum(&spec, seed);
            let big = c
                .iter()
                .max_by(|a, b| a.amplitude_m.total_cmp(&b.amplitude_m))
                .unwrap();
            assert!((big.omega_rad_s - wp).abs() <= dw, "seed {seed}");
            c.iter().map(|c| c.amplitude_m.powi(2) / 2.0).sum::<f64>()
        })
        .collect();
    let mean = energies.iter().sum::<f64>() / seeds as f64;
    let sd = (energies.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (seeds - 1) as f64).sqrt();
    // 400 seeds: the mean is known to 5.3 % / 20 = 0.27 %
    assert!((mean / band - 1.0).abs() < 0.01, "{}", mean / band);
    assert!((sd / band - 0.053).abs() < 0.012, "scatter {}", sd / band);
    // directions: spread about beta0, none beyond pi; s = 0 is long-crested
    let c = draw_spectrum(&spec, 1);
    assert!(c
        .iter()
        .all(|c| c.direction_rad.abs() <= std::f64::consts::PI));
    assert!(c.iter().any(|c| c.direction_rad != 0.0));
    let crest = SpectrumSpec {
        spreading_s: 0.0,
        direction_rad: 0.5,
        ..spec
    };
    assert!(draw_spectrum(&crest, 1)
        .iter()
        .all(|c| c.direction_rad == 0.5));
}

#[test]
fn test_the_same_seed_draws_the_same_sea_and_the_table_flies_it_again() {
    // GIVEN a spectrum sea and the table it was drawn into
    let p = with(&[
        "surface.model=\"spectrum\"",
        "surface.hs_m=0.4",
        "environment.seed=9",
    ]);
    let drawn = p.surface.resolve(p.environment.seed);
    assert_eq!(drawn, p.surface.resolve(9));
    assert_ne!(drawn, p.surface.resolve(10));
    let dir = std::env::temp_dir().join(format!("uauv-waves-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("waves.csv");
    std::fs::write(&table, sitl::plant::surface::table_csv(&drawn)).unwrap();
    // WHEN the components model loads it (an overlay naming it relative to itself)
    let overlay = dir.join("sea.toml");
    std::fs::write(
        &overlay,
        "[surface]\nmodel = \"components\"\ntable = \"waves.csv\"\n",
    )
    .unwrap();
    let q = VehicleParams::load(ParamSources {
        overlays: vec![overlay.clone()],
        ..ParamSources::default()
    })
    .unwrap();
    let loaded: Vec<WaveComponent> = q.surface.resolve(12345);
    assert_eq!(loaded, drawn);
    // THEN the scenario flies the identical trajectory
    let cols = StateCsv::<Vec<u8>>::columns().len();
    assert_eq!(
        scenario_rows("cross-medium", &p, cols),
        scenario_rows("cross-medium", &q, cols)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The error of loading these settings on top of the bundled file, or of an overlay file.
fn refused(sets: &[&str]) -> String {
    VehicleParams::load(ParamSources {
        sets: sets.iter().map(|s| s.to_string()).collect(),
        ..ParamSources::default()
    })
    .unwrap_err()
    .to_string()
}

#[test]
fn test_bad_sea_input_is_refused_naming_the_file_and_key() {
    let spectrum = "surface.model=\"spectrum\"";
    for (sets, key) in [
        (vec![spectrum, "surface.hs_m=-0.1"], "surface.hs_m"),
        (vec![spectrum, "surface.hs_m=nan"], "surface.hs_m"),
        (vec![spectrum, "surface.tp_s=0.0"], "surface.tp_s"),
        (vec![spectrum, "surface.tp_s=inf"], "surface.tp_s"),
        (vec![spectrum, "surface.n_components=0"], "surface.n_components"),
        (
            vec![
                "surface.model=\"components\"",
                "surface.components=[{ amplitude_m = -1.0, period_s = 3.0, direction_deg = 0.0, phase_deg = 0.0 }]",
            ],
            "surface.components[0].amplitude_m",
        ),
        (
            vec![
                "surface.model=\"components\"",
                "surface.components=[{ amplitude_m = 0.1, period_s = -3.0, direction_deg = 0.0, phase_deg = 0.0 }]",
            ],
            "surface.components[0].period_s",
        ),
        (vec!["surface.model=\"components\""], "surface.components"),
        (
            vec!["surface.model=\"components\"", "surface.table=\"/nonexistent/waves.csv\""],
            "surface.table",
        ),
        (vec!["surface.model=\"choppy\""], "surface.model"),
        (vec!["immersion.model=\"pods\""], "immersion.model"),
        (vec!["immersion.hub_volume_fraction=1.0"], "immersion.hub_volume_fraction"),
    ] {
        let e = refused(&sets);
        assert!(e.contains(&format!("`{key}`")) && e.starts_with("--set "), "{sets:?}: {e}");
    }
    // a file names itself: an overlay with a bad period and an unreadable table
    let dir = std::env::temp_dir().join(format!("uauv-waves-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    std::fs::write(&f, "[surface]\nmodel = \"spectrum\"\ntp_s = -2.0\n").unwrap();
    let e = VehicleParams::load(ParamSources {
        overlays: vec![f.clone()],
        ..ParamSources::default()
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with(&f.display().to_string()) && e.contains("`surface.tp_s`"),
        "{e}"
    );
    std::fs::write(dir.join("waves.csv"), "j,amplitude_m,omega_rad_s\n0,1,1\n").unwrap();
    std::fs::write(
        &f,
        "[surface]\nmodel = \"components\"\ntable = \"waves.csv\"\n",
    )
    .unwrap();
    let e = VehicleParams::load(ParamSources {
        overlays: vec![f.clone()],
        ..ParamSources::default()
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with(&f.display().to_string())
            && e.contains("`surface.table`")
            && e.contains("direction_rad"),
        "{e}"
    );
    // unknown keys in a component
    let e = refused(&[
        "surface.model=\"components\"",
        "surface.components=[{ amplitude = 0.1, period_s = 3.0, direction_deg = 0.0, phase_deg = 0.0 }]",
    ]);
    assert!(e.contains("surface.components[0].amplitude"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn test_a_base_file_without_the_sea_sections_is_still_complete() {
    let text: String = sitl::plant::params::BUNDLED_TOML
        .split("\n[surface]")
        .next()
        .unwrap()
        .to_string();
    let p = VehicleParams::from_toml_str(&text, "old.toml").unwrap();
    assert_eq!(p, VehicleParams::chen2019());
    assert!(p.is_flat_vehicle());
}

/// Fly the cross-medium scenario in `p`'s sea; (CSV text, mode events).
fn fly_cross(p: &VehicleParams) -> (String, Vec<String>) {
    let sc = Scenario::bundled("cross-medium").unwrap();
    let mut csv = StateCsv::new(Vec::new()).unwrap();
    let opts = RunOptions {
        record: true,
        progress: false,
    };
    let run = run_to_csv(&sc, p, opts, &mut csv).unwrap();
    let text = String::from_utf8(csv.into_inner().unwrap()).unwrap();
    (text, run.events.into_iter().map(|(_, e)| e).collect())
}

#[test]
fn test_scenario_in_each_sea_model_crosses_and_logs_the_sea() {
    for (name, sets) in [
        (
            "components",
            vec![
                "surface.model=\"components\"",
                "surface.components=[{ amplitude_m = 0.1, period_s = 3.0, direction_deg = 20.0, phase_deg = 0.0 }, { amplitude_m = 0.05, period_s = 2.2, direction_deg = -40.0, phase_deg = 90.0 }]",
            ],
        ),
        (
            "spectrum",
            vec!["surface.model=\"spectrum\"", "surface.hs_m=0.3", "surface.tp_s=3.0"],
        ),
    ] {
        let p = with(&sets);
        let (text, events) = fly_cross(&p);
        // THEN the CSV has the sea's columns, clear_m = z - eta on every row, eta moving
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
        assert_eq!(&head[head.len() - 3..], &["eta_m", "clear_m", "ks_v"], "{name}");
        let (z, eta, clear) = (col("z_m"), col("eta_m"), col("clear_m"));
        let mut etas = Vec::new();
        for l in lines {
            let f: Vec<f64> = l
                .split(',')
                .enumerate()
                .filter(|(i, _)| [z, eta, clear].contains(i))
                .map(|(_, v)| v.parse().unwrap())
                .collect();
            assert!((f[0] - f[1] - f[2]).abs() < 1e-12, "{name}: {l}");
            etas.push(f[1]);
        }
        let range = etas.iter().cloned().fold(f64::MIN, f64::max)
            - etas.iter().cloned().fold(f64::MAX, f64::min);
        assert!(range > 0.1, "{name}: eta range {range}");
        // AND the vehicle model crosses down and back up through the moving surface
        for want in ["ENTRY_DIVE -> WATER", "EXIT_ACCEL -> AIR"] {
            assert!(events.iter().any(|e| e.contains(want)), "{name}: {events:?}");
        }
        assert!(!events.iter().any(|e| e.contains("SURFACE")), "{name}: {events:?}");
    }
    // the elements model logs each rotor's share
    let (text, _) = fly_cross(&with(&[
        "surface.model=\"spectrum\"",
        "immersion.model=\"elements\"",
    ]));
    let head = text.lines().next().unwrap();
    assert!(
        head.ends_with("eta_m,clear_m,ks_v,kr1,kr2,kr3,kr4"),
        "{head}"
    );
}

#[test]
fn test_the_sea_state_overlays_load_inside_their_sea_states() {
    // WMO sea states: 2 = Hs 0.1-0.5 m, 3 = 0.5-1.25 m; steepness under DNV's 1/15
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for (file, lo, hi) in [
        ("sea-state-2.toml", 0.1, 0.5),
        ("sea-state-3.toml", 0.5, 1.25),
    ] {
        let p = VehicleParams::load(ParamSources {
            overlays: vec![root.join("params/overlays").join(file)],
            ..ParamSources::default()
        })
        .unwrap();
        assert_eq!(
            p.surface.kind(),
            sitl::plant::SurfaceModel::Spectrum,
            "{file}"
        );
        let s = &p.surface;
        assert!(s.hs_m > lo && s.hs_m < hi, "{file}");
        assert!(
            TAU * s.hs_m / (9.81 * s.tp_s * s.tp_s) <= 1.0 / 15.0,
            "{file}"
        );
    }
}
