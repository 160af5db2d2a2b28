//! The scenario file (`params/scenarios/NAME.toml`) and its validation, the bundled scenarios, and
//! what a scenario sets up for a run: the plant parameters (its `[plant]` overlay), the firmware
//! parameters (the vehicle model its `firmware_model` names, then its `[params]`) and the start
//! state.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context};
use firmware_core::params::{Param, ParamStore};
use nalgebra::Vector3;
use serde::Deserialize;

use super::trajectory::{yes, Trajectory};
use crate::bridge::{self, FirmwareModel};
use crate::plant::{PlantState, VehicleParams};

/// The scenarios shipped in `params/scenarios/`, compiled in so tests and benches need no files.
pub const BUNDLED: [(&str, &str); 6] = [
    (
        "air-step",
        include_str!("../../../params/scenarios/air-step.toml"),
    ),
    (
        "water-step",
        include_str!("../../../params/scenarios/water-step.toml"),
    ),
    (
        "cross-medium",
        include_str!("../../../params/scenarios/cross-medium.toml"),
    ),
    (
        "water-long-leg",
        include_str!("../../../params/scenarios/water-long-leg.toml"),
    ),
    (
        "water-long-leg-nav",
        include_str!("../../../params/scenarios/water-long-leg-nav.toml"),
    ),
    (
        "air-long-leg",
        include_str!("../../../params/scenarios/air-long-leg.toml"),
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
    firmware_model: FirmwareModel,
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
    /// The vehicle model the firmware starts from (`firmware_model = "plant" | "nominal"`; `sitl
    /// scenario --firmware-model` replaces it); `[params]` VEH_* keys still go on top.
    pub firmware_model: FirmwareModel,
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
            firmware_model: f.firmware_model,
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

    /// Switch the robust laws off in both media (`SMC_A_ROBUST = SMC_W_ROBUST = 0` over the
    /// `[params]`): the paper's laws as printed, which reproduce the pre-issue-8 runs byte for
    /// byte (`sitl scenario --paper-laws`; checked by sitl/tests/robust_paper_laws.rs).
    pub fn use_paper_laws(&mut self) {
        for p in [Param::SMC_A_ROBUST, Param::SMC_W_ROBUST] {
            self.params.insert(p.name().to_string(), 0.0);
        }
    }

    /// The firmware parameters: defaults, the vehicle model `firmware_model` gives for the plant
    /// `vehicle` ([`bridge::firmware_vehicle_values`]), then the scenario's `[params]` (which
    /// win, VEH_* keys among them).
    pub fn firmware_params(&self, vehicle: &VehicleParams) -> anyhow::Result<ParamStore> {
        let mut store = ParamStore::new();
        bridge::apply_firmware_model(&mut store, vehicle, self.firmware_model)?;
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
    fn test_firmware_model_key_keeps_the_model_nominal_and_params_win() {
        // GIVEN the water step with a plant 10 % heavier
        let base = BUNDLED[1].1;
        let plant = "\n[plant.vehicle]\nmass_kg = 1.32\n";
        let p = VehicleParams::chen2019();
        let fly = |head: &str, tail: &str| {
            let s = Scenario::from_toml_str(&format!("{head}{base}{plant}{tail}"), "t").unwrap();
            let v = s.vehicle(&p).unwrap();
            assert_eq!(v.vehicle.mass_kg, 1.32);
            (
                s.firmware_model,
                s.firmware_params(&v).unwrap().get(Param::VEH_MASS),
            )
        };
        // THEN by default the firmware gets the plant's mass, with the key the bundled one, and
        // a [params] VEH_MASS wins over both
        assert_eq!(fly("", ""), (FirmwareModel::Plant, 1.32));
        let nominal = "firmware_model = \"nominal\"\n";
        assert_eq!(fly(nominal, ""), (FirmwareModel::Nominal, 1.2));
        let params = "\n[params]\nVEH_MASS = 1.25\n";
        assert_eq!(fly(nominal, params).1, 1.25);
        assert_eq!(fly("", params).1, 1.25);
        let e = Scenario::from_toml_str(&format!("firmware_model = \"exact\"\n{base}"), "t")
            .unwrap_err();
        assert!(format!("{e:#}").contains("exact"), "{e:#}");
    }

    #[test]
    fn floating_altitude_matches_the_spec() {
        // ks = 1.2 / (1000 * 2e-3) = 0.6 -> h = 0.25 (1 - 1.2) = -0.05 m
        let h = crate::plant::floating_altitude_m(&VehicleParams::chen2019());
        assert!((h + 0.05).abs() < 1e-12);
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
}
