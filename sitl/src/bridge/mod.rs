//! The one crossing between the plant (f64, nalgebra) and the firmware (f32 arrays):
//! plant state -> firmware [`Feedback`], firmware [`Actuators`] -> plant input, the firmware's
//! vehicle-model parameters (`VEH_*`, `MOT_OMEGA_MAX`, `MED_EPS`) for a plant
//! ([`firmware_vehicle_values`]: the plant's own [`VehicleParams`], so the controller's model and
//! the plant agree, or the bundled vehicle's, [`FirmwareModel`]), and the firmware's SIM_*
//! settings <-> the plant's [`Environment`] (the link faults among them are the host's,
//! `sim::link_faults`).
//!
//! Frames do not change here: both sides use the paper's ENU / body FLU.
//!
//! Also the loader of `params/controller.toml` (the firmware's control defaults keyed by parameter
//! name: the `control` group of the table, which a test keeps it equal to; the vehicle model is
//! not in it, it comes from the vehicle file).

mod euler_f32;

use std::path::Path;

use firmware_core::feedback::{Actuators, Feedback};
use firmware_core::params::sim::{SimSettings, MOTOR_THRUST_FACTOR};
use firmware_core::params::{Group, Param, ParamError, ParamStore};
use firmware_core::sensors::Sensors;
use nalgebra::Vector3;

use crate::plant::{Environment, PlantInput, PlantState, VehicleParams};

/// The true plant state as the firmware sees it (estimator-free), f64 -> f32, on flat water.
pub fn feedback(state: &PlantState) -> Feedback {
    feedback_with_clearance(state, state.position_enu_m.z)
}

/// [`feedback`] with the CG's clearance above the local surface (`Plant::clearance_m`): what a
/// pressure sensor and a range finder give, told as the surface's height under the CG
/// (`Feedback::surface_height_m` = z - clearance, exactly 0 on flat water).
pub fn feedback_with_clearance(state: &PlantState, clearance_m: f64) -> Feedback {
    let q = state.attitude.quaternion();
    let v = state.velocity_enu_m_s();
    let p = &state.position_enu_m;
    let w = &state.rates_body_rad_s;
    Feedback {
        position_enu_m: [p.x as f32, p.y as f32, p.z as f32],
        velocity_enu_m_s: [v.x as f32, v.y as f32, v.z as f32],
        attitude_q: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
        euler_rad: euler_f32::euler_f32(&state.attitude),
        rates_body_rad_s: [w.x as f32, w.y as f32, w.z as f32],
        rotor_omega_rad_s: f64_to_f32_4(&state.rotor_omega_rad_s),
        arm_angle_rad: state.arm_angle_rad as f32,
        surface_height_m: (p.z - clearance_m) as f32,
    }
}

/// What the sensors report of the plant state: the specific force, from the mean acceleration
/// over the last step (`previous_velocity_enu_m_s` a step of `dt_s` ago; an IMU's delta
/// velocity over its sample) and the plant's gravity `gravity_m_s2`, and the GNSS fix
/// (`gps_fix`, false when SIM_GPS_OFF failed it).
pub fn sensors(
    state: &PlantState,
    previous_velocity_enu_m_s: &Vector3<f64>,
    dt_s: f64,
    gravity_m_s2: f64,
    gps_fix: bool,
) -> Sensors {
    let a_enu = (state.velocity_enu_m_s() - previous_velocity_enu_m_s) / dt_s;
    // Specific force: acceleration minus gravity (g points down, -z in ENU).
    let f_enu = a_enu + Vector3::new(0.0, 0.0, gravity_m_s2);
    let f = state.attitude.inverse_transform_vector(&f_enu);
    Sensors {
        specific_force_body_m_s2: [f.x as f32, f.y as f32, f.z as f32],
        gps_fix,
    }
}

// Written out: `[T; N]::map` is not always inlined and this runs every step.
fn f64_to_f32_4(a: &[f64; 4]) -> [f32; 4] {
    [a[0] as f32, a[1] as f32, a[2] as f32, a[3] as f32]
}

/// Firmware actuator commands as plant input, f32 -> f64.
pub fn plant_input(act: &Actuators) -> PlantInput {
    PlantInput {
        rotor_omega_cmd_rad_s: {
            let w = &act.rotor_omega_cmd_rad_s;
            [w[0].into(), w[1].into(), w[2].into(), w[3].into()]
        },
        arm_angle_cmd_rad: f64::from(act.arm_angle_cmd_rad),
    }
}

/// Which vehicle model the firmware flies with (`--firmware-model`, a scenario's
/// `firmware_model`): the choice every entry point (`sitl run`, `sitl scenario`) hands to
/// [`firmware_vehicle_values`]. See docs/control.md, "The firmware's model and the plant".
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FirmwareModel {
    /// The plant's own values: the firmware knows the vehicle it flies exactly.
    #[default]
    Plant,
    /// The bundled vehicle (Table A1, `params/chen2019.toml`: the firmware table's `VEH_*`
    /// defaults), whatever overlays change the plant: a vehicle that is not its model.
    Nominal,
}

impl FirmwareModel {
    /// Name as on the command line and in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            FirmwareModel::Plant => "plant",
            FirmwareModel::Nominal => "nominal",
        }
    }
}

/// The firmware's vehicle-model parameters (the table's `vehicle` group) for a run against the
/// plant `p`: the one place that decides them. [`FirmwareModel::Plant`]: derived from the plant's
/// parameters ([`vehicle_model_values`]); [`FirmwareModel::Nominal`]: the firmware's own defaults
/// (the bundled vehicle), whatever `p` is.
pub fn firmware_vehicle_values(p: &VehicleParams, model: FirmwareModel) -> [(Param, f32); 28] {
    let mut values = vehicle_model_values(p);
    if model == FirmwareModel::Nominal {
        for (param, value) in values.iter_mut() {
            *value = param.default_value();
        }
    }
    values
}

/// The firmware's vehicle-model parameters (the table's `vehicle` group) derived from the
/// plant's.
pub fn vehicle_model_values(p: &VehicleParams) -> [(Param, f32); 28] {
    let b = &p.vehicle;
    let m = &p.medium;
    let a = &p.added_mass;
    [
        (Param::VEH_MASS, b.mass_kg as f32),
        (Param::VEH_VOLUME, b.volume_m3 as f32),
        (Param::VEH_G, m.gravity_m_s2 as f32),
        (Param::VEH_RHO_W, m.rho_water_kg_m3 as f32),
        (Param::VEH_KT_AIR, p.kt_air() as f32),
        (Param::VEH_KQ_AIR, p.kq_air() as f32),
        (Param::VEH_KT_WAT, p.kt_water() as f32),
        (Param::VEH_KQ_WAT, p.kq_water() as f32),
        (Param::VEH_ARM_L, b.arm_length_m as f32),
        (Param::VEH_JX, b.jx_kg_m2 as f32),
        (Param::VEH_JY, b.jy_kg_m2 as f32),
        (Param::VEH_JZ, b.jz_kg_m2 as f32),
        (Param::VEH_JR, p.rotor.jr_kg_m2 as f32),
        (Param::VEH_CB_X, b.buoyancy_x_m as f32),
        (Param::VEH_CB_Y, b.buoyancy_y_m as f32),
        (Param::VEH_CB_Z, b.buoyancy_z_m as f32),
        (Param::VEH_ADDM_X, a.m_u_kg as f32),
        (Param::VEH_ADDM_Y, a.m_v_kg as f32),
        (Param::VEH_ADDM_Z, a.m_w_kg as f32),
        (Param::VEH_ADDJ_X, a.m_p_kg_m2 as f32),
        (Param::VEH_ADDJ_Y, a.m_q_kg_m2 as f32),
        (Param::VEH_ADDJ_Z, a.m_r_kg_m2 as f32),
        (Param::VEH_CD_W, m.cd_water as f32),
        (Param::VEH_AREA_X, b.area_x_m2 as f32),
        (Param::VEH_AREA_Y, b.area_y_m2 as f32),
        (Param::VEH_AREA_Z, b.area_z_m2 as f32),
        (Param::MOT_OMEGA_MAX, p.omega_max_rad_s() as f32),
        (Param::MED_EPS, m.eps_m as f32),
    ]
}

// The SIM_* parameters (issue 5) describe the plant's world: at boot they are set from the
// vehicle file's `[environment]` so a ground station reads the world the plant starts in, and a
// changed SIM_* parameter changes that one thing. The firmware only carries them.

/// The plant's environment that `s` describes.
pub fn environment(s: &SimSettings) -> Environment {
    let d3 = |v: [f32; 3]| v.map(f64::from);
    Environment {
        wind_enu_m_s: d3(s.wind_enu_m_s),
        current_enu_m_s: d3(s.current_enu_m_s),
        wind_turbulence_m_s: f64::from(s.wind_turbulence_m_s),
        current_turbulence_m_s: f64::from(s.current_turbulence_m_s),
        turbulence_time_s: f64::from(s.turbulence_time_s),
        seed: u64::from(s.seed),
        force_body_n: d3(s.force_body_n),
        moment_body_n_m: d3(s.moment_body_n_m),
        motor_thrust_factor: s.motor_thrust_factor.map(f64::from),
        arm_stuck: s.arm_stuck,
        arm_rate_factor: f64::from(s.arm_rate_factor),
    }
}

/// The SIM_* parameter values of an environment.
pub fn sim_params(e: &Environment) -> Vec<(Param, f32)> {
    let f = |x: f64| x as f32;
    let mut out = vec![
        (Param::SIM_WIND_E, f(e.wind_enu_m_s[0])),
        (Param::SIM_WIND_N, f(e.wind_enu_m_s[1])),
        (Param::SIM_WIND_U, f(e.wind_enu_m_s[2])),
        (Param::SIM_WIND_TURB, f(e.wind_turbulence_m_s)),
        (Param::SIM_CUR_E, f(e.current_enu_m_s[0])),
        (Param::SIM_CUR_N, f(e.current_enu_m_s[1])),
        (Param::SIM_CUR_U, f(e.current_enu_m_s[2])),
        (Param::SIM_CUR_TURB, f(e.current_turbulence_m_s)),
        (Param::SIM_TURB_TAU, f(e.turbulence_time_s)),
        (Param::SIM_SEED, e.seed as f32),
        (Param::SIM_DF_X, f(e.force_body_n[0])),
        (Param::SIM_DF_Y, f(e.force_body_n[1])),
        (Param::SIM_DF_Z, f(e.force_body_n[2])),
        (Param::SIM_DM_X, f(e.moment_body_n_m[0])),
        (Param::SIM_DM_Y, f(e.moment_body_n_m[1])),
        (Param::SIM_DM_Z, f(e.moment_body_n_m[2])),
        (Param::SIM_ARM_STUCK, f32::from(u8::from(e.arm_stuck))),
        (Param::SIM_ARM_RATE, f(e.arm_rate_factor)),
    ];
    for (p, m) in MOTOR_THRUST_FACTOR.iter().zip(&e.motor_thrust_factor) {
        out.push((*p, f(*m)));
    }
    out
}

/// Whether two settings describe the same plant environment (the link part and the sensors'
/// faults aside).
pub fn same_environment(a: &SimSettings, b: &SimSettings) -> bool {
    let link = |s: &SimSettings| SimSettings {
        link_loss_pct: 0.0,
        link_blackout: false,
        gps_off: false,
        ..*s
    };
    link(a) == link(b)
}

/// A vehicle value the firmware's parameter table refuses (outside its range).
#[derive(Debug, thiserror::Error)]
#[error("vehicle parameter {param} = {value} does not fit the firmware's table: {error:?}")]
pub struct ModelParamError {
    /// Firmware parameter.
    pub param: Param,
    /// The value derived from the plant's parameters.
    pub value: f32,
    /// Why the table refused it.
    pub error: ParamError,
}

/// Set the firmware's vehicle-model parameters from the plant's. All-or-nothing: on error the
/// store is unchanged.
pub fn apply_vehicle_params(
    store: &mut ParamStore,
    p: &VehicleParams,
) -> Result<(), ModelParamError> {
    apply_firmware_model(store, p, FirmwareModel::Plant)
}

/// Set the firmware's vehicle-model parameters for the plant `p` as `model` says
/// ([`firmware_vehicle_values`]). All-or-nothing: on error the store is unchanged.
pub fn apply_firmware_model(
    store: &mut ParamStore,
    p: &VehicleParams,
    model: FirmwareModel,
) -> Result<(), ModelParamError> {
    let mut next = store.clone();
    for (param, value) in firmware_vehicle_values(p, model) {
        next.set(param, value).map_err(|error| ModelParamError {
            param,
            value,
            error,
        })?;
    }
    *store = next;
    Ok(())
}

/// Why `params/controller.toml` (or another controller defaults file) cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ControllerFileError {
    /// Unreadable file.
    #[error("{origin}: cannot read: {source}")]
    Io {
        /// File.
        origin: String,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
    /// Not TOML.
    #[error("{origin}: not valid TOML: {message}")]
    Syntax {
        /// File.
        origin: String,
        /// Parser message.
        message: String,
    },
    /// A key that is not a firmware parameter or is one the vehicle file sets, or a value that
    /// is not a number.
    #[error("{origin}: `{key}`: {reason}")]
    Key {
        /// File.
        origin: String,
        /// Key.
        key: String,
        /// What is wrong.
        reason: String,
    },
}

/// Parse a controller defaults file: a flat TOML table `PARAM_NAME = number`. Every key must be a
/// firmware parameter other than the vehicle model and the SIM_* world (both come from the
/// vehicle file) and every value inside its range; all-or-nothing.
pub fn parse_controller_toml(
    text: &str,
    origin: &str,
) -> Result<Vec<(Param, f32)>, ControllerFileError> {
    let table: toml::Table =
        text.parse()
            .map_err(|e: toml::de::Error| ControllerFileError::Syntax {
                origin: origin.to_string(),
                message: e.message().to_string(),
            })?;
    let mut out = Vec::with_capacity(table.len());
    for (key, value) in &table {
        let bad = |reason: &str| ControllerFileError::Key {
            origin: origin.to_string(),
            key: key.clone(),
            reason: reason.to_string(),
        };
        let v = match value {
            toml::Value::Float(f) => *f as f32,
            toml::Value::Integer(i) => *i as f32,
            _ => return Err(bad("expected a number")),
        };
        let Some(param) = Param::from_name(key) else {
            return Err(bad("no such firmware parameter"));
        };
        // Both would be overwritten at boot without a word.
        match param.group() {
            Group::Control | Group::Nav => {}
            Group::Vehicle => {
                return Err(bad(
                    "vehicle model: set from the vehicle file (--params), not here",
                ))
            }
            Group::Sim => {
                return Err(bad(
                    "simulated world: set from the vehicle file's [environment], not here",
                ))
            }
        }
        let def = param.def();
        if !def.accepts(v) {
            return Err(bad(&format!("{v} outside [{}, {}]", def.min, def.max)));
        }
        out.push((param, v));
    }
    Ok(out)
}

/// Read and parse a controller defaults file (see [`parse_controller_toml`]).
pub fn load_controller_toml(path: &Path) -> Result<Vec<(Param, f32)>, ControllerFileError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ControllerFileError::Io {
        origin: origin.clone(),
        source,
    })?;
    parse_controller_toml(&text, &origin)
}

/// `params/controller.toml` as it must read: every row of the `control` group with its default,
/// unit and doc.
pub fn controller_toml_from_table() -> String {
    let mut out = String::from(
        "# Firmware control defaults (CONTROL helper), keyed by parameter name: the control group\n\
         # of the one table, firmware-core/src/params/control.rs; a test keeps the two equal\n\
         # (regenerate: sitl param-table --format controller-toml). The controller's vehicle\n\
         # model (VEH_*, MOT_OMEGA_MAX, MED_EPS) is not here: it comes from the vehicle file\n\
         # (params/chen2019.toml, --params) via sitl::bridge::apply_vehicle_params.\n",
    );
    for d in Group::Control.params().map(Param::def) {
        let unit = if d.unit.is_empty() { "-" } else { d.unit };
        out.push_str(&format!(
            "{} = {:?} # [{unit}] {}\n",
            d.name, d.default, d.doc
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn feedback_converts_every_field() {
        let mut s = PlantState::at_rest(Vector3::new(1.0, -2.0, 3.0), [0.1, -0.2, 0.3]);
        s.rotor_omega_rad_s = [1.0, 2.0, 3.0, 4.0];
        s.arm_angle_rad = 0.5;
        s.rates_body_rad_s = Vector3::new(0.01, 0.02, 0.03);
        let fb = feedback(&s);
        assert_eq!(fb.position_enu_m, [1.0, -2.0, 3.0]);
        assert!((fb.euler_rad[0] - 0.1).abs() < 1e-6 && (fb.euler_rad[2] - 0.3).abs() < 1e-6);
        assert_eq!(fb.rotor_omega_rad_s, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(fb.arm_angle_rad, 0.5);
        let n: f32 = fb.attitude_q.iter().map(|c| c * c).sum();
        assert!((n - 1.0).abs() < 1e-6);
        // the firmware's quaternion agrees with its Euler angles
        let q = firmware_core::frames::quaternion_from_euler(fb.euler_rad);
        for i in 0..4 {
            assert!(
                (q[i] - fb.attitude_q[i]).abs() < 1e-5,
                "{q:?} {:?}",
                fb.attitude_q
            );
        }
    }

    #[test]
    fn plant_input_converts() {
        let a = Actuators {
            rotor_omega_cmd_rad_s: [100.0, 200.0, 300.0, 400.0],
            arm_angle_cmd_rad: 3.0,
        };
        let i = plant_input(&a);
        assert_eq!(i.rotor_omega_cmd_rad_s, [100.0, 200.0, 300.0, 400.0]);
        assert_eq!(i.arm_angle_cmd_rad, 3.0);
    }

    #[test]
    fn test_vehicle_defaults_are_what_the_bundled_vehicle_file_gives() {
        // GIVEN the bundled params/chen2019.toml as the plant reads it WHEN the SITL derives the
        // firmware's vehicle model from it THEN that is every row of the vehicle group, each
        // equal to the firmware's default bit for bit: applying it changes nothing.
        let p = VehicleParams::chen2019();
        let values = vehicle_model_values(&p);
        let rows: Vec<Param> = values.iter().map(|(param, _)| *param).collect();
        assert_eq!(rows, Group::Vehicle.params().collect::<Vec<_>>());
        for (param, value) in values {
            let d = param.default_value();
            assert_eq!(
                d.to_bits(),
                value.to_bits(),
                "{param}: default {d}, plant {value}"
            );
        }
        let mut store = ParamStore::new();
        apply_vehicle_params(&mut store, &p).unwrap();
        assert_eq!(store, ParamStore::new());
        // and another vehicle file reaches the model
        let mut heavy = p.clone();
        heavy.vehicle.mass_kg = 1.5;
        heavy.rotor.ct_air *= 2.0;
        apply_vehicle_params(&mut store, &heavy).unwrap();
        assert_eq!(store.get(Param::VEH_MASS), 1.5);
        assert_eq!(store.get(Param::VEH_KT_AIR), heavy.kt_air() as f32);
        assert_ne!(
            store.get(Param::VEH_KT_AIR),
            Param::VEH_KT_AIR.default_value()
        );
    }

    #[test]
    fn test_nominal_firmware_model_ignores_the_plant() {
        // GIVEN a plant 10 % heavier in sea water WHEN the firmware keeps the nominal model THEN
        // every vehicle-group value is the table's default (the bundled vehicle); with the plant
        // model it follows the plant.
        let mut p = VehicleParams::chen2019();
        p.vehicle.mass_kg = 1.32;
        p.medium.rho_water_kg_m3 = 1025.0;
        let nominal = firmware_vehicle_values(&p, FirmwareModel::Nominal);
        for (param, value) in nominal {
            assert_eq!(value.to_bits(), param.default_value().to_bits(), "{param}");
        }
        let plant = firmware_vehicle_values(&p, FirmwareModel::Plant);
        assert_eq!(plant, vehicle_model_values(&p));
        let mass =
            |v: &[(Param, f32); 28]| v.iter().find(|(q, _)| *q == Param::VEH_MASS).unwrap().1;
        assert_eq!((mass(&nominal), mass(&plant)), (1.2, 1.32));
        let mut store = ParamStore::new();
        apply_firmware_model(&mut store, &p, FirmwareModel::Nominal).unwrap();
        assert_eq!(store, ParamStore::new());
        apply_firmware_model(&mut store, &p, FirmwareModel::Plant).unwrap();
        assert_eq!(store.get(Param::VEH_RHO_W), 1025.0);
        assert_eq!(FirmwareModel::default(), FirmwareModel::Plant);
    }

    #[test]
    fn controller_file_refuses_unknown_and_out_of_range() {
        assert_eq!(
            parse_controller_toml("SMC_AZ_K1 = 2.0\nNAV_TKO_ALT = 3", "t").unwrap(),
            [(Param::NAV_TKO_ALT, 3.0), (Param::SMC_AZ_K1, 2.0)]
        );
        // what the vehicle file sets has no place here: it would be overwritten at boot
        for key in ["MED_EPS = 0.3", "VEH_MASS = 1.3", "SIM_WIND_E = 1.0"] {
            let e = parse_controller_toml(key, "t").unwrap_err().to_string();
            assert!(e.contains("vehicle file"), "{e}");
        }
        let e = parse_controller_toml("NOPE = 1.0", "t")
            .unwrap_err()
            .to_string();
        assert!(e.contains("NOPE") && e.contains("no such"), "{e}");
        let e = parse_controller_toml("SMC_AZ_K1 = -5.0", "t")
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside"), "{e}");
        let e = parse_controller_toml("SMC_AZ_K1 = \"x\"", "t")
            .unwrap_err()
            .to_string();
        assert!(e.contains("number"), "{e}");
        assert!(parse_controller_toml("SMC_AZ_K1 = = 1", "t").is_err());
    }

    #[test]
    fn out_of_range_vehicle_leaves_the_store_unchanged() {
        let mut p = VehicleParams::chen2019();
        p.vehicle.mass_kg = 1.0e6;
        let mut store = ParamStore::new();
        let before = store.clone();
        let err = apply_vehicle_params(&mut store, &p).unwrap_err();
        assert_eq!(err.param, Param::VEH_MASS);
        assert_eq!(store, before);
    }

    #[test]
    fn test_default_settings_are_the_default_environment() {
        assert_eq!(environment(&SimSettings::default()), Environment::default());
    }

    #[test]
    fn test_environment_round_trips_through_the_sim_params() {
        let mut env = Environment {
            wind_enu_m_s: [1.5, -2.0, 0.25],
            current_enu_m_s: [0.5, 0.0, -0.125],
            wind_turbulence_m_s: 0.75,
            current_turbulence_m_s: 0.125,
            turbulence_time_s: 2.0,
            seed: 42,
            force_body_n: [0.5, 0.0, -1.0],
            moment_body_n_m: [0.0, 0.0625, 0.0],
            motor_thrust_factor: [1.0, 0.5, 1.0, 0.0],
            arm_stuck: true,
            arm_rate_factor: 0.5,
        };
        let mut store = ParamStore::new();
        for (p, v) in sim_params(&env) {
            store
                .set(p, v)
                .unwrap_or_else(|e| panic!("{p} = {v}: {e:?}"));
        }
        let back = environment(&SimSettings::from_params(&store, false));
        assert_eq!(back, env);
        env.arm_stuck = false;
        assert_ne!(back, env);
    }

    #[test]
    fn test_same_environment_ignores_the_link() {
        let a = SimSettings::default();
        let mut b = a;
        b.link_loss_pct = 50.0;
        b.link_blackout = true;
        assert!(same_environment(&a, &b));
        b.arm_stuck = true;
        assert!(!same_environment(&a, &b));
    }
}
