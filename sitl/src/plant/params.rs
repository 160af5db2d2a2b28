//! Vehicle parameters: the TOML file (`params/chen2019.toml`), overlays, `--set`, validation.
//!
//! Loading is all-or-nothing: a file is read and parsed whole, each layer is checked against the
//! schema (the bundled file's keys and value types) before it is merged, and the merged result is
//! decoded and validated before anything is returned. Errors name the file, the key and the rule.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::PathBuf;
use std::sync::OnceLock;

use firmware_core::params::vehicle::{
    rad_s_from_rpm, thrust_coefficient_n_s2, torque_coefficient_n_m_s2,
};
use serde::{Deserialize, Serialize};
use toml::{Table, Value};

use super::environment::Environment;
use super::surface::{draw_spectrum, parse_table_csv, SpectrumSpec, WaveComponent};

/// The bundled parameter file, compiled in.
pub const BUNDLED_TOML: &str = include_str!("../../../params/chen2019.toml");
/// How the bundled file is named in errors and in `sitl params`.
pub const BUNDLED_ORIGIN: &str = "params/chen2019.toml (bundled)";

/// Rigid body: mass, volume, inertia, buoyancy centre, projected areas (Table A1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyParams {
    /// m [kg].
    pub mass_kg: f64,
    /// V [m^3], displaced volume fully submerged.
    pub volume_m3: f64,
    /// l [m], CG to rotor axis.
    pub arm_length_m: f64,
    /// Jx [kg m^2].
    pub jx_kg_m2: f64,
    /// Jy [kg m^2].
    pub jy_kg_m2: f64,
    /// Jz [kg m^2].
    pub jz_kg_m2: f64,
    /// x_f [m], buoyancy centre, body frame.
    pub buoyancy_x_m: f64,
    /// y_f [m].
    pub buoyancy_y_m: f64,
    /// z_f [m].
    pub buoyancy_z_m: f64,
    /// Sx [m^2].
    pub area_x_m2: f64,
    /// Sy [m^2].
    pub area_y_m2: f64,
    /// Sz [m^2].
    pub area_z_m2: f64,
}

/// Rotors and motors (Table A1, spec).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorParams {
    /// r [m], propeller radius.
    pub radius_m: f64,
    /// cT [-], thrust factor in air.
    pub ct_air: f64,
    /// cQ [-], torque factor in air.
    pub cq_air: f64,
    /// cTw [-], thrust factor in water.
    pub ct_water: f64,
    /// cQw [-], torque factor in water.
    pub cq_water: f64,
    /// Jr [kg m^2], motor and propeller inertia.
    pub jr_kg_m2: f64,
    /// Omega_max [rpm].
    pub omega_max_rpm: f64,
    /// tau_m [s], first-order motor lag; 0 = ideal.
    pub motor_lag_s: f64,
}

/// Arm servo (spec).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmParams {
    /// Time to turn the arms from 0 to pi at constant rate [s].
    pub flip_time_s: f64,
}

/// Media and drag (Table A1, spec).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MediumParams {
    /// g [m/s^2].
    pub gravity_m_s2: f64,
    /// rho [kg/m^3], air.
    pub rho_air_kg_m3: f64,
    /// rho_w [kg/m^3], water.
    pub rho_water_kg_m3: f64,
    /// epsilon [m], transition layer of eq. (20).
    pub eps_m: f64,
    /// Cdw [-].
    pub cd_water: f64,
    /// Cda [-].
    pub cd_air: f64,
    /// kx [N m s^2].
    pub kx_n_m_s2: f64,
    /// ky [N m s^2].
    pub ky_n_m_s2: f64,
    /// kz [N m s^2].
    pub kz_n_m_s2: f64,
    /// k_wp [N m/rad], waterplane restoring stiffness at the surface (deviation from the spec,
    /// docs/model.md); 0 restores the spec.
    pub waterplane_stiffness_n_m_rad: f64,
}

/// Added mass and added inertia of eq. (12), full values (scaled by ks in the model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AddedMassParams {
    /// m_u [kg].
    pub m_u_kg: f64,
    /// m_v [kg].
    pub m_v_kg: f64,
    /// m_w [kg].
    pub m_w_kg: f64,
    /// m_p [kg m^2].
    pub m_p_kg_m2: f64,
    /// m_q [kg m^2].
    pub m_q_kg_m2: f64,
    /// m_r [kg m^2].
    pub m_r_kg_m2: f64,
}

/// Integration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegrationParams {
    /// Fixed RK4 step [s].
    pub dt_s: f64,
}

/// One regular wave component as the vehicle file gives it (`[surface] components`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentParams {
    /// A [m].
    pub amplitude_m: f64,
    /// T [s]; w = 2 pi / T.
    pub period_s: f64,
    /// Direction of travel [deg], ENU, from east toward north.
    pub direction_deg: f64,
    /// Phase [deg].
    pub phase_deg: f64,
}

/// The sea surface (`shared/spec/waves.md` section 1). Optional in a base file: absent means
/// the bundled defaults (flat).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceParams {
    /// "flat" | "components" | "spectrum".
    pub model: String,
    /// `components`: the components, unless `table` names a `waves.csv`.
    pub components: Vec<ComponentParams>,
    /// `components`: a `waves.csv` to read the components from ("" = none); relative to the
    /// file that names it (the working directory for `--set`).
    pub table: String,
    /// `spectrum`: Hs [m].
    pub hs_m: f64,
    /// `spectrum`: Tp [s].
    pub tp_s: f64,
    /// `spectrum`: JONSWAP peak enhancement gamma [-].
    pub gamma: f64,
    /// `spectrum`: mean direction of travel [deg].
    pub direction_deg: f64,
    /// `spectrum`: s of cos^2s spreading; 0 = long-crested.
    pub spreading_s: f64,
    /// `spectrum`: N.
    pub n_components: u32,
    /// `spectrum`: lower band edge / wp.
    pub w_min_factor: f64,
    /// `spectrum`: upper band edge / wp.
    pub w_max_factor: f64,
    /// The components read from `table` (filled by the loader; not a key).
    #[serde(skip)]
    pub loaded: Vec<WaveComponent>,
}

/// How the vehicle meets the water (`shared/spec/waves.md` section 2). Optional in a base file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImmersionParams {
    /// "vehicle" (one body, ks at the CG) | "elements" (four pods, four rotor discs).
    pub model: String,
    /// f_h: share of V in a hub at the buoyancy centre [-].
    pub hub_volume_fraction: f64,
    /// e_p [m]: half-thickness of a pod's ks.
    pub pod_half_thickness_m: f64,
    /// e_r [m]: half-thickness of a rotor disc's share.
    pub rotor_half_thickness_m: f64,
}

/// The surface models.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SurfaceModel {
    /// z = 0, still.
    Flat,
    /// Given components.
    Components,
    /// Drawn from JONSWAP.
    Spectrum,
}

impl SurfaceParams {
    /// The model named by `model` (checked by the loader).
    pub fn kind(&self) -> SurfaceModel {
        match self.model.as_str() {
            "components" => SurfaceModel::Components,
            "spectrum" => SurfaceModel::Spectrum,
            _ => SurfaceModel::Flat,
        }
    }

    /// The spectrum's inputs in radians.
    pub fn spectrum(&self) -> SpectrumSpec {
        SpectrumSpec {
            hs_m: self.hs_m,
            tp_s: self.tp_s,
            gamma: self.gamma,
            direction_rad: self.direction_deg.to_radians(),
            spreading_s: self.spreading_s,
            n_components: self.n_components as usize,
            w_min_factor: self.w_min_factor,
            w_max_factor: self.w_max_factor,
        }
    }

    /// The components the sea is made of with `seed` (`environment.seed`); empty when flat.
    pub fn resolve(&self, seed: u64) -> Vec<WaveComponent> {
        match self.kind() {
            SurfaceModel::Flat => Vec::new(),
            SurfaceModel::Spectrum => draw_spectrum(&self.spectrum(), seed),
            SurfaceModel::Components if !self.table.is_empty() => self.loaded.clone(),
            SurfaceModel::Components => self
                .components
                .iter()
                .map(|c| WaveComponent {
                    amplitude_m: c.amplitude_m,
                    omega_rad_s: std::f64::consts::TAU / c.period_s,
                    direction_rad: c.direction_deg.to_radians(),
                    phase_rad: c.phase_deg.to_radians(),
                })
                .collect(),
        }
    }

    /// Every rule: (key, value, rule) of the first broken one.
    fn check(&self) -> Result<(), (String, String, String)> {
        let bad = |k: &str, v: f64, r: &str| {
            Err((format!("surface.{k}"), format_value(v), r.to_string()))
        };
        let kind = match self.model.as_str() {
            "flat" => SurfaceModel::Flat,
            "components" => SurfaceModel::Components,
            "spectrum" => SurfaceModel::Spectrum,
            other => {
                return Err((
                    "surface.model".into(),
                    format!("{other:?}"),
                    "must be \"flat\", \"components\" or \"spectrum\"".into(),
                ))
            }
        };
        for (i, c) in self.components.iter().enumerate() {
            let k = |f: &str| format!("components[{i}].{f}");
            if !(c.amplitude_m.is_finite() && c.amplitude_m >= 0.0) {
                return bad(&k("amplitude_m"), c.amplitude_m, "must be finite and >= 0");
            }
            if !(c.period_s.is_finite() && c.period_s > 0.0) {
                return bad(&k("period_s"), c.period_s, "must be finite and > 0");
            }
            for (f, v) in [
                ("direction_deg", c.direction_deg),
                ("phase_deg", c.phase_deg),
            ] {
                if !v.is_finite() {
                    return bad(&k(f), v, "must be finite");
                }
            }
        }
        if kind == SurfaceModel::Components {
            if !self.table.is_empty() && !self.components.is_empty() {
                return Err((
                    "surface.table".into(),
                    format!("{:?}", self.table),
                    "give `components` or `table`, not both".into(),
                ));
            }
            if self.table.is_empty() && self.components.is_empty() {
                return Err((
                    "surface.components".into(),
                    "[]".into(),
                    "model \"components\" needs at least one component (or a `table`)".into(),
                ));
            }
        }
        let spectrum = kind == SurfaceModel::Spectrum;
        let rules: [(&str, f64, bool, &str); 7] = [
            (
                "hs_m",
                self.hs_m,
                self.hs_m.is_finite() && self.hs_m >= 0.0,
                "must be finite and >= 0",
            ),
            (
                "tp_s",
                self.tp_s,
                self.tp_s.is_finite() && self.tp_s > 0.0,
                "must be finite and > 0",
            ),
            (
                "gamma",
                self.gamma,
                self.gamma.is_finite() && (1.0..=20.0).contains(&self.gamma),
                "must be in [1, 20]",
            ),
            (
                "direction_deg",
                self.direction_deg,
                self.direction_deg.is_finite(),
                "must be finite",
            ),
            (
                "spreading_s",
                self.spreading_s,
                self.spreading_s.is_finite() && self.spreading_s >= 0.0,
                "must be finite and >= 0",
            ),
            (
                "w_min_factor",
                self.w_min_factor,
                self.w_min_factor.is_finite() && self.w_min_factor > 0.0,
                "must be finite and > 0",
            ),
            (
                "w_max_factor",
                self.w_max_factor,
                self.w_max_factor.is_finite() && self.w_max_factor > self.w_min_factor,
                "must be finite and > w_min_factor",
            ),
        ];
        for (k, v, ok, rule) in rules {
            if !ok {
                return bad(k, v, rule);
            }
        }
        if spectrum && !(1..=4096).contains(&self.n_components) {
            return bad(
                "n_components",
                f64::from(self.n_components),
                "a spectrum needs 1 to 4096 components",
            );
        }
        Ok(())
    }
}

/// The immersion models.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImmersionModel {
    /// One body, ks at the CG (the paper's).
    Vehicle,
    /// Pods and rotor discs, each with its own share.
    Elements,
}

impl ImmersionParams {
    /// The model named by `model` (checked by the loader).
    pub fn kind(&self) -> ImmersionModel {
        if self.model == "elements" {
            ImmersionModel::Elements
        } else {
            ImmersionModel::Vehicle
        }
    }

    fn check(&self) -> Result<(), (String, String, String)> {
        if !matches!(self.model.as_str(), "vehicle" | "elements") {
            return Err((
                "immersion.model".into(),
                format!("{:?}", self.model),
                "must be \"vehicle\" or \"elements\"".into(),
            ));
        }
        let f = self.hub_volume_fraction;
        if !(f.is_finite() && (0.0..1.0).contains(&f)) {
            return Err((
                "immersion.hub_volume_fraction".into(),
                format_value(f),
                "must be in [0, 1)".into(),
            ));
        }
        for (k, v) in [
            ("pod_half_thickness_m", self.pod_half_thickness_m),
            ("rotor_half_thickness_m", self.rotor_half_thickness_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((
                    format!("immersion.{k}"),
                    format_value(v),
                    "must be finite and > 0".into(),
                ));
            }
        }
        Ok(())
    }
}

/// Every parameter of the plant; sections as in `params/chen2019.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// `[vehicle]`.
    pub vehicle: BodyParams,
    /// `[rotor]`.
    pub rotor: RotorParams,
    /// `[arm]`.
    pub arm: ArmParams,
    /// `[medium]`.
    pub medium: MediumParams,
    /// `[added_mass]`.
    pub added_mass: AddedMassParams,
    /// `[environment]`: the initial disturbances and faults.
    pub environment: Environment,
    /// `[integration]`.
    pub integration: IntegrationParams,
    /// `[surface]` (optional in a base file).
    pub surface: SurfaceParams,
    /// `[immersion]` (optional in a base file).
    pub immersion: ImmersionParams,
}

/// Sections a base file may leave out (the bundled values hold): the sea came after the
/// paper's model, and a vehicle file written before it stays complete.
const OPTIONAL_SECTIONS: [&str; 2] = ["surface", "immersion"];

/// Where a parameter set comes from: a base file, overlays on top, then single settings. Plain
/// data, so the plant needs no command line; the flags `--params`, `--overlay`, `--set` convert
/// into it.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ParamSources {
    /// Complete base file [default: the bundled `params/chen2019.toml`].
    pub base: Option<PathBuf>,
    /// Partial TOML files layered on top, in order.
    pub overlays: Vec<PathBuf>,
    /// `section.key=value` settings (value parsed as TOML), applied last, in order.
    pub sets: Vec<String>,
}

impl From<&ParamSources> for ParamSources {
    fn from(s: &ParamSources) -> ParamSources {
        s.clone()
    }
}

/// A parameter file, overlay or `--set` that cannot be used. Each names where and what.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    /// The file cannot be read.
    #[error("{origin}: cannot read: {source}")]
    Io {
        origin: String,
        #[source]
        source: std::io::Error,
    },
    /// Not valid TOML.
    #[error("{origin}: not valid TOML: {message}")]
    Syntax { origin: String, message: String },
    /// A key the schema does not have.
    #[error("{origin}: unknown key `{key}`")]
    UnknownKey { origin: String, key: String },
    /// A key a base file must have.
    #[error("{origin}: missing key `{key}`")]
    MissingKey { origin: String, key: String },
    /// A value of the wrong TOML type.
    #[error("{origin}: key `{key}`: expected {expected}, found {found}")]
    WrongType {
        origin: String,
        key: String,
        expected: String,
        found: String,
    },
    /// A value that breaks a rule (non-finite, mass <= 0, ...).
    #[error("{origin}: key `{key}` = {value}: {rule}")]
    Invalid {
        origin: String,
        key: String,
        value: String,
        rule: String,
    },
    /// A `--set` argument that is not `section.key=value`.
    #[error("--set `{arg}`: {reason}")]
    BadSet { arg: String, reason: String },
    /// Decoding failed after the schema check (should not happen; kept for safety).
    #[error("{origin}: {message}")]
    Decode { origin: String, message: String },
}

/// The schema: the bundled file parsed as a TOML table.
fn schema() -> &'static Table {
    static SCHEMA: OnceLock<Table> = OnceLock::new();
    SCHEMA.get_or_init(|| {
        BUNDLED_TOML
            .parse::<Table>()
            .expect("bundled params/chen2019.toml is valid TOML (tested)")
    })
}

fn type_name(v: &Value) -> String {
    match v {
        Value::String(_) => "a string".into(),
        Value::Integer(_) => "an integer".into(),
        Value::Float(_) => "a float".into(),
        Value::Boolean(_) => "a boolean".into(),
        Value::Datetime(_) => "a datetime".into(),
        Value::Array(a) => format!("an array of {}", a.len()),
        Value::Table(_) => "a table".into(),
    }
}

fn expected_name(reference: &Value) -> String {
    match reference {
        Value::Float(_) => "a number".into(),
        Value::Integer(_) => "a non-negative integer".into(),
        Value::Boolean(_) => "a boolean".into(),
        Value::Array(a) => format!("an array of {} numbers", a.len()),
        Value::Table(_) => "a table".into(),
        other => type_name(other),
    }
}

fn value_fits(reference: &Value, v: &Value) -> bool {
    match (reference, v) {
        (Value::Float(_), Value::Float(_) | Value::Integer(_)) => true,
        (Value::Integer(_), Value::Integer(i)) => *i >= 0,
        (Value::Boolean(_), Value::Boolean(_)) => true,
        (Value::String(_), Value::String(_)) => true,
        // An empty reference array is a list of any length (`surface.components`: its entries
        // are checked by `check_components`).
        (Value::Array(r), Value::Array(_)) if r.is_empty() => true,
        (Value::Array(r), Value::Array(a)) => {
            r.len() == a.len() && r.iter().zip(a).all(|(re, e)| value_fits(re, e))
        }
        _ => false,
    }
}

/// Check one layer against the schema: every key known, every value of the right type.
fn check_layer(
    layer: &Table,
    reference: &Table,
    origin: &str,
    prefix: &str,
) -> Result<(), ParamsError> {
    for (k, v) in layer {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let Some(r) = reference.get(k) else {
            return Err(ParamsError::UnknownKey {
                origin: origin.into(),
                key,
            });
        };
        match (r, v) {
            (Value::Table(rt), Value::Table(vt)) => check_layer(vt, rt, origin, &key)?,
            (Value::Array(_), Value::Array(a)) if key == "surface.components" => {
                check_components(a, origin)?
            }
            _ if value_fits(r, v) => {}
            _ => {
                return Err(ParamsError::WrongType {
                    origin: origin.into(),
                    key,
                    expected: expected_name(r),
                    found: type_name(v),
                })
            }
        }
    }
    Ok(())
}

/// `surface.components`: each entry a table of the four numbers of [`ComponentParams`].
fn check_components(list: &[Value], origin: &str) -> Result<(), ParamsError> {
    const KEYS: [&str; 4] = ["amplitude_m", "period_s", "direction_deg", "phase_deg"];
    for (i, e) in list.iter().enumerate() {
        let key = format!("surface.components[{i}]");
        let Value::Table(t) = e else {
            return Err(ParamsError::WrongType {
                origin: origin.into(),
                key,
                expected: "a table { amplitude_m, period_s, direction_deg, phase_deg }".into(),
                found: type_name(e),
            });
        };
        for (k, v) in t {
            if !KEYS.contains(&k.as_str()) {
                return Err(ParamsError::UnknownKey {
                    origin: origin.into(),
                    key: format!("{key}.{k}"),
                });
            }
            if !matches!(v, Value::Float(_) | Value::Integer(_)) {
                return Err(ParamsError::WrongType {
                    origin: origin.into(),
                    key: format!("{key}.{k}"),
                    expected: "a number".into(),
                    found: type_name(v),
                });
            }
        }
        if let Some(k) = KEYS.iter().find(|k| !t.contains_key(**k)) {
            return Err(ParamsError::MissingKey {
                origin: origin.into(),
                key: format!("{key}.{k}"),
            });
        }
    }
    Ok(())
}

/// Fill the optional sections a base file leaves out with the bundled values.
fn fill_optional(table: &mut Table) {
    for s in OPTIONAL_SECTIONS {
        if !table.contains_key(s) {
            table.insert(s.to_string(), schema()[s].clone());
        }
    }
}

/// A relative `surface.table` in a layer read from the file `origin` is relative to that file
/// (spec: "relative to the naming file"); one from `--set` stays relative to the working
/// directory.
fn resolve_table_path(layer: &mut Table, origin: &str) {
    // A scenario's `[plant]` is named "FILE [plant]": relative to FILE.
    let file = std::path::Path::new(origin.split(" [").next().unwrap_or(origin));
    if !file.is_file() {
        return;
    }
    let Some(Value::Table(surface)) = layer.get_mut("surface") else {
        return;
    };
    if let Some(Value::String(t)) = surface.get_mut("table") {
        let p = std::path::Path::new(t.as_str());
        if !t.is_empty() && p.is_relative() {
            if let Some(dir) = file.parent() {
                *t = dir.join(p).display().to_string();
            }
        }
    }
}

/// A base file must have every key of the schema.
fn check_complete(
    layer: &Table,
    reference: &Table,
    origin: &str,
    prefix: &str,
) -> Result<(), ParamsError> {
    for (k, r) in reference {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (r, layer.get(k)) {
            (_, None) if prefix.is_empty() && OPTIONAL_SECTIONS.contains(&k.as_str()) => {}
            (_, None) => {
                return Err(ParamsError::MissingKey {
                    origin: origin.into(),
                    key,
                })
            }
            (Value::Table(rt), Some(Value::Table(vt))) => check_complete(vt, rt, origin, &key)?,
            _ => {}
        }
    }
    Ok(())
}

/// Merge `layer` into `base` (leaves replace), recording who wrote each leaf.
fn merge(base: &mut Table, layer: Table, origin: &str, prefix: &str, origins: &mut Origins) {
    for (k, v) in layer {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (base.get_mut(&k), v) {
            (Some(Value::Table(bt)), Value::Table(vt)) => merge(bt, vt, origin, &key, origins),
            (_, v) => {
                origins.insert(key, origin.to_string());
                base.insert(k, v);
            }
        }
    }
}

/// Which layer set each key (for error messages after merging).
type Origins = BTreeMap<String, String>;

fn parse_table(text: &str, origin: &str) -> Result<Table, ParamsError> {
    text.parse::<Table>().map_err(|e| ParamsError::Syntax {
        origin: origin.into(),
        message: e.to_string().trim_end().to_string(),
    })
}

fn read_file(path: &std::path::Path) -> Result<(String, String), ParamsError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Io {
        origin: origin.clone(),
        source,
    })?;
    Ok((text, origin))
}

/// Turn `section.key=value` into a one-leaf table; the value is parsed as TOML.
fn parse_set(arg: &str) -> Result<Table, ParamsError> {
    let bad = |reason: &str| ParamsError::BadSet {
        arg: arg.into(),
        reason: reason.into(),
    };
    let (key, value) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected section.key=value"))?;
    let parts: Vec<&str> = key.trim().split('.').collect();
    if parts.len() < 2 || parts.iter().any(|p| p.is_empty()) {
        return Err(bad("the key must be section.key, e.g. vehicle.mass_kg"));
    }
    let doc = format!("v = {}", value.trim());
    let mut t = doc
        .parse::<Table>()
        .map_err(|_| bad("the value is not a TOML value (numbers, true/false, [a, b, c])"))?;
    let mut leaf = t.remove("v").ok_or_else(|| bad("empty value"))?;
    for part in parts.iter().rev() {
        let mut tab = Table::new();
        tab.insert((*part).to_string(), leaf);
        leaf = Value::Table(tab);
    }
    match leaf {
        Value::Table(t) => Ok(t),
        _ => unreachable!("wrapped in at least one table"),
    }
}

/// Decode a checked table and validate it; errors are attributed through `origins`.
fn finish(
    table: Table,
    origins: &Origins,
    default_origin: &str,
) -> Result<VehicleParams, ParamsError> {
    let params: VehicleParams = Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| ParamsError::Decode {
            origin: default_origin.into(),
            message: e.to_string(),
        })?;
    if let Err((key, value, rule)) = params.check() {
        let origin = origins
            .get(&key)
            .or_else(|| origins.get(key.split('[').next().unwrap_or(&key)))
            .cloned()
            .unwrap_or_else(|| default_origin.to_string());
        return Err(ParamsError::Invalid {
            origin,
            key,
            value: format_value(value),
            rule: rule.into(),
        });
    }
    let mut params = params;
    // A sea rule broken by a value nobody set (e.g. "components" without any) is the doing of
    // whoever chose the section's model.
    let attribute = |key: &str| {
        let section_model = format!("{}.model", key.split('.').next().unwrap_or(key));
        origins
            .get(key)
            .or_else(|| origins.get(key.split('[').next().unwrap_or(key)))
            .or_else(|| origins.get(&section_model))
            .cloned()
            .unwrap_or_else(|| default_origin.to_string())
    };
    if let Err((key, value, rule)) = params.check_sea() {
        return Err(ParamsError::Invalid {
            origin: attribute(&key),
            key,
            value,
            rule,
        });
    }
    params.load_table().map_err(|rule| ParamsError::Invalid {
        origin: attribute("surface.table"),
        key: "surface.table".into(),
        value: format!("{:?}", params.surface.table),
        rule,
    })?;
    Ok(params)
}

fn format_value(v: f64) -> String {
    format!("{v}")
}

impl VehicleParams {
    /// The bundled `params/chen2019.toml` (Table A1 and the spec's defaults).
    pub fn chen2019() -> VehicleParams {
        VehicleParams::from_toml_str(BUNDLED_TOML, BUNDLED_ORIGIN)
            .expect("bundled params/chen2019.toml is complete and valid (tested)")
    }

    /// Parse a complete parameter file; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<VehicleParams, ParamsError> {
        let mut table = parse_table(text, origin)?;
        check_layer(&table, schema(), origin, "")?;
        check_complete(&table, schema(), origin, "")?;
        fill_optional(&mut table);
        resolve_table_path(&mut table, origin);
        finish(table, &Origins::new(), origin)
    }

    /// Layer overlay files (partial, known keys only) and `section.key=value` settings on top.
    pub fn with_layers(
        base_text: &str,
        base_origin: &str,
        overlays: &[(String, String)],
        sets: &[String],
    ) -> Result<VehicleParams, ParamsError> {
        let mut table = parse_table(base_text, base_origin)?;
        check_layer(&table, schema(), base_origin, "")?;
        check_complete(&table, schema(), base_origin, "")?;
        fill_optional(&mut table);
        resolve_table_path(&mut table, base_origin);
        let mut origins = Origins::new();
        for (text, origin) in overlays {
            let mut layer = parse_table(text, origin)?;
            check_layer(&layer, schema(), origin, "")?;
            resolve_table_path(&mut layer, origin);
            merge(&mut table, layer, origin, "", &mut origins);
        }
        for arg in sets {
            let layer = parse_set(arg)?;
            let origin = format!("--set {arg}");
            check_layer(&layer, schema(), &origin, "")?;
            merge(&mut table, layer, &origin, "", &mut origins);
        }
        finish(table, &origins, base_origin)
    }

    /// Load `sources`: the base file (default: the bundled one), then each overlay in order, then
    /// each `section.key=value` setting. Nothing is returned unless all of it is valid. Takes
    /// anything that converts into [`ParamSources`] (the command-line flags do).
    pub fn load(sources: impl Into<ParamSources>) -> Result<VehicleParams, ParamsError> {
        let sources = sources.into();
        let (base, base_origin) = match &sources.base {
            Some(path) => read_file(path)?,
            None => (BUNDLED_TOML.to_string(), BUNDLED_ORIGIN.to_string()),
        };
        let overlays = sources
            .overlays
            .iter()
            .map(|p| read_file(p))
            .collect::<Result<Vec<_>, _>>()?;
        VehicleParams::with_layers(&base, &base_origin, &overlays, &sources.sets)
    }

    /// The parameters as a complete TOML file (loads back to the same values).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("plain numbers and tables always serialize")
    }

    /// Validate every value; the error names the key and the rule.
    pub fn validate(&self) -> Result<(), ParamsError> {
        self.check()
            .map_err(|(key, value, rule)| ParamsError::Invalid {
                origin: "parameters".into(),
                key,
                value: format_value(value),
                rule: rule.into(),
            })?;
        self.check_sea()
            .map_err(|(key, value, rule)| ParamsError::Invalid {
                origin: "parameters".into(),
                key,
                value,
                rule,
            })
    }

    /// The `[surface]` and `[immersion]` rules (string-valued keys among them).
    fn check_sea(&self) -> Result<(), (String, String, String)> {
        self.surface.check()?;
        self.immersion.check()
    }

    /// Read `surface.table` into `surface.loaded` (model "components" with a table); the
    /// loaders call it, and whoever decodes parameters another way must (campaign draws).
    pub fn load_table(&mut self) -> Result<(), String> {
        self.surface.loaded.clear();
        if self.surface.kind() != SurfaceModel::Components || self.surface.table.is_empty() {
            return Ok(());
        }
        let text = std::fs::read_to_string(&self.surface.table)
            .map_err(|e| format!("cannot read: {e}"))?;
        self.surface.loaded = parse_table_csv(&text)?;
        Ok(())
    }

    /// Whether the plant is today's one-body model on a flat, still plane (no wave code runs).
    pub fn is_flat_vehicle(&self) -> bool {
        self.surface.kind() == SurfaceModel::Flat
            && self.immersion.kind() == ImmersionModel::Vehicle
    }

    /// The rules: (key, value, rule) of the first broken one.
    fn check(&self) -> Result<(), (String, f64, &'static str)> {
        #[derive(Clone, Copy)]
        enum Rule {
            Positive,
            NonNegative,
            Finite,
        }
        use Rule::*;
        let b = &self.vehicle;
        let r = &self.rotor;
        let m = &self.medium;
        let a = &self.added_mass;
        let rules = [
            ("vehicle.mass_kg", b.mass_kg, Positive),
            ("vehicle.volume_m3", b.volume_m3, Positive),
            ("vehicle.arm_length_m", b.arm_length_m, Positive),
            ("vehicle.jx_kg_m2", b.jx_kg_m2, Positive),
            ("vehicle.jy_kg_m2", b.jy_kg_m2, Positive),
            ("vehicle.jz_kg_m2", b.jz_kg_m2, Positive),
            ("vehicle.buoyancy_x_m", b.buoyancy_x_m, Finite),
            ("vehicle.buoyancy_y_m", b.buoyancy_y_m, Finite),
            ("vehicle.buoyancy_z_m", b.buoyancy_z_m, Finite),
            ("vehicle.area_x_m2", b.area_x_m2, NonNegative),
            ("vehicle.area_y_m2", b.area_y_m2, NonNegative),
            ("vehicle.area_z_m2", b.area_z_m2, NonNegative),
            ("rotor.radius_m", r.radius_m, Positive),
            ("rotor.ct_air", r.ct_air, Positive),
            ("rotor.cq_air", r.cq_air, Positive),
            ("rotor.ct_water", r.ct_water, Positive),
            ("rotor.cq_water", r.cq_water, Positive),
            ("rotor.jr_kg_m2", r.jr_kg_m2, NonNegative),
            ("rotor.omega_max_rpm", r.omega_max_rpm, Positive),
            ("rotor.motor_lag_s", r.motor_lag_s, NonNegative),
            ("arm.flip_time_s", self.arm.flip_time_s, Positive),
            ("medium.gravity_m_s2", m.gravity_m_s2, NonNegative),
            ("medium.rho_air_kg_m3", m.rho_air_kg_m3, NonNegative),
            ("medium.rho_water_kg_m3", m.rho_water_kg_m3, Positive),
            ("medium.eps_m", m.eps_m, Positive),
            ("medium.cd_water", m.cd_water, NonNegative),
            ("medium.cd_air", m.cd_air, NonNegative),
            ("medium.kx_n_m_s2", m.kx_n_m_s2, NonNegative),
            ("medium.ky_n_m_s2", m.ky_n_m_s2, NonNegative),
            ("medium.kz_n_m_s2", m.kz_n_m_s2, NonNegative),
            (
                "medium.waterplane_stiffness_n_m_rad",
                m.waterplane_stiffness_n_m_rad,
                NonNegative,
            ),
            ("added_mass.m_u_kg", a.m_u_kg, NonNegative),
            ("added_mass.m_v_kg", a.m_v_kg, NonNegative),
            ("added_mass.m_w_kg", a.m_w_kg, NonNegative),
            ("added_mass.m_p_kg_m2", a.m_p_kg_m2, NonNegative),
            ("added_mass.m_q_kg_m2", a.m_q_kg_m2, NonNegative),
            ("added_mass.m_r_kg_m2", a.m_r_kg_m2, NonNegative),
            ("integration.dt_s", self.integration.dt_s, Positive),
        ];
        for (key, v, rule) in rules {
            let (ok, text) = match rule {
                Positive => (v.is_finite() && v > 0.0, "must be finite and > 0"),
                NonNegative => (v.is_finite() && v >= 0.0, "must be finite and >= 0"),
                Finite => (v.is_finite(), "must be finite"),
            };
            if !ok {
                return Err((key.into(), v, text));
            }
        }
        if self.integration.dt_s > MAX_DT_S {
            return Err((
                "integration.dt_s".into(),
                self.integration.dt_s,
                "must be <= 0.1 s (RK4 of the rotor and drag terms is not meaningful above)",
            ));
        }
        self.environment
            .check()
            .map_err(|(k, v, rule)| (format!("environment.{k}"), v, rule))
    }

    // ---- derived coefficients (eq. 2 and the spec), by the functions the firmware's defaults
    // of the bundled vehicle are computed with ----

    /// kT in air [N s^2] = cT rho_air pi r^4 (eq. 2).
    pub fn kt_air(&self) -> f64 {
        thrust_coefficient_n_s2(
            self.rotor.ct_air,
            self.medium.rho_air_kg_m3,
            self.rotor.radius_m,
        )
    }

    /// kQ in air [N m s^2] = cQ rho_air pi r^5 (eq. 2).
    pub fn kq_air(&self) -> f64 {
        torque_coefficient_n_m_s2(
            self.rotor.cq_air,
            self.medium.rho_air_kg_m3,
            self.rotor.radius_m,
        )
    }

    /// kT in water [N s^2] = cTw rho_w pi r^4 (eq. 2).
    pub fn kt_water(&self) -> f64 {
        thrust_coefficient_n_s2(
            self.rotor.ct_water,
            self.medium.rho_water_kg_m3,
            self.rotor.radius_m,
        )
    }

    /// kQ in water [N m s^2] = cQw rho_w pi r^5 (eq. 2).
    pub fn kq_water(&self) -> f64 {
        torque_coefficient_n_m_s2(
            self.rotor.cq_water,
            self.medium.rho_water_kg_m3,
            self.rotor.radius_m,
        )
    }

    /// Omega_max [rad/s].
    pub fn omega_max_rad_s(&self) -> f64 {
        rad_s_from_rpm(self.rotor.omega_max_rpm)
    }

    /// Integration step [s].
    pub fn dt_s(&self) -> f64 {
        self.integration.dt_s
    }

    /// Arm servo rate [rad/s]: pi per flip time.
    pub fn arm_rate_rad_s(&self) -> f64 {
        PI / self.arm.flip_time_s
    }

    /// Rotor speed for hover in air, level: sqrt(m g / (4 kT_air)) [rad/s].
    pub fn hover_omega_air_rad_s(&self) -> f64 {
        (self.vehicle.mass_kg * self.medium.gravity_m_s2 / (4.0 * self.kt_air())).sqrt()
    }

    /// Net buoyancy fully submerged, rho_w g V - m g [N] (positive: floats).
    pub fn net_buoyancy_n(&self) -> f64 {
        (self.medium.rho_water_kg_m3 * self.vehicle.volume_m3 - self.vehicle.mass_kg)
            * self.medium.gravity_m_s2
    }
}

/// Largest accepted integration step [s].
pub const MAX_DT_S: f64 = 0.1;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_file_loads_and_matches_table_a1() {
        let p = VehicleParams::chen2019();
        assert_eq!(p.vehicle.mass_kg, 1.2);
        assert_eq!(p.vehicle.volume_m3, 2.0e-3);
        assert_eq!(p.rotor.ct_air, 3.5e-2);
        assert_eq!(p.medium.eps_m, 0.25);
        assert_eq!(p.added_mass.m_u_kg, 1.0);
        assert_eq!(p.environment, Environment::default());
    }

    #[test]
    fn derived_coefficients_match_the_spec() {
        let p = VehicleParams::chen2019();
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(p.kt_air(), 7.18e-5) < 2e-3, "{}", p.kt_air());
        assert!(rel(p.kq_air(), 3.47e-8) < 2e-3, "{}", p.kq_air());
        assert!(rel(p.kt_water(), 7.90e-6) < 2e-3, "{}", p.kt_water());
        assert!(rel(p.kq_water(), 4.80e-6) < 2e-3, "{}", p.kq_water());
        assert!((p.hover_omega_air_rad_s() - 202.4).abs() < 0.1);
        assert!((p.net_buoyancy_n() - 7.848).abs() < 1e-9);
        assert!((p.omega_max_rad_s() - 890.118).abs() < 1e-3);
    }

    #[test]
    fn toml_round_trip_is_exact() {
        let p = VehicleParams::chen2019();
        let q = VehicleParams::from_toml_str(&p.to_toml_string(), "round trip").unwrap();
        assert_eq!(p, q);
    }

    #[test]
    fn load_takes_plain_sources() {
        let sources = ParamSources {
            sets: vec!["vehicle.mass_kg=1.3".into()],
            ..ParamSources::default()
        };
        assert_eq!(VehicleParams::load(&sources).unwrap().vehicle.mass_kg, 1.3);
        let bad = ParamSources {
            overlays: vec![PathBuf::from("/nonexistent/overlay.toml")],
            ..ParamSources::default()
        };
        let e = VehicleParams::load(bad).unwrap_err().to_string();
        assert!(
            e.starts_with("/nonexistent/overlay.toml: cannot read"),
            "{e}"
        );
    }

    #[test]
    fn set_parses_nested_keys_and_toml_values() {
        let t = parse_set("environment.wind_enu_m_s=[1, 2.5, 0]").unwrap();
        let w = &t["environment"]["wind_enu_m_s"];
        assert_eq!(w.as_array().unwrap().len(), 3);
        assert!(parse_set("mass_kg=1").is_err());
        assert!(parse_set("vehicle.mass_kg").is_err());
        assert!(parse_set("vehicle.mass_kg=heavy").is_err());
    }
}
