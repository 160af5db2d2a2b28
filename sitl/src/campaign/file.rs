//! The campaign file (`params/campaigns/NAME.toml`), what it resolves to, and its validation.
//!
//! Everything a campaign computes comes from [`Inputs`]: the campaign file's text, the base's text
//! (scenario TOML, `.plan` JSON or waypoint list) and the effective base vehicle file, plus the
//! run count and seed. They are stored in `DIR/campaign.json`, so `--rerun`, `--resume` and
//! `--merge` rebuild exactly the same [`Campaign`] even if the files have changed since.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context};
use firmware_core::params::{Group, Param, ParamStore};
use serde::{Deserialize, Serialize};
use toml::Value;

use super::dist::{self, Kind, Spec};
use super::firmware_model::{self, FirmwareModel};
use super::plan::{self, Mission};
use crate::plant::VehicleParams;
use crate::scenario::{Scenario, SetpointTable, Trajectory, BUNDLED};

/// Version of `campaign.json`.
pub const MANIFEST_FORMAT: u32 = 1;
/// Where `sitl run` puts home when nothing says otherwise (`--home`'s default).
pub const DEFAULT_HOME: (f64, f64, f32) = (38.867, 121.531, 0.0);

/// The texts a campaign is computed from (stored as `DIR/campaign.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// Format of this record.
    pub format: u32,
    /// The campaign file's name as given.
    pub campaign_origin: String,
    /// Its text.
    pub campaign_text: String,
    /// The base's file name (or `bundled NAME`).
    pub base_origin: String,
    /// The base's text.
    pub base_text: String,
    /// Where the base vehicle came from (`--params`, overlays, sets).
    pub vehicle_origin: String,
    /// The effective base vehicle file (complete TOML).
    pub vehicle_toml: String,
    /// Number of runs (`--runs` or the file's).
    pub runs: u64,
    /// Seed (`--seed` or the file's).
    pub seed: u64,
}

impl Inputs {
    /// Whether both compute the same campaign: the same texts, runs and seed (file names aside:
    /// the same scenario may be found as a file from one directory and bundled from another).
    pub fn same_campaign(&self, other: &Inputs) -> bool {
        self.format == other.format
            && self.campaign_text == other.campaign_text
            && self.base_text == other.base_text
            && self.vehicle_toml == other.vehicle_toml
            && self.runs == other.runs
            && self.seed == other.seed
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CampaignFile {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    description: String,
    #[serde(default)]
    scenario: Option<String>,
    #[serde(default)]
    plan: Option<String>,
    #[serde(default)]
    waypoints: Option<String>,
    #[serde(default)]
    home: Option<[f64; 3]>,
    // Either may come from the command line instead (--runs, --seed).
    #[serde(default)]
    runs: Option<u64>,
    #[serde(default)]
    seed: Option<u64>,
    #[serde(default)]
    firmware_model: FirmwareModel,
    #[serde(default)]
    time_limit_s: Option<f64>,
    #[serde(default)]
    log_rate_hz: Option<f64>,
    #[serde(default)]
    plant: toml::Table,
    #[serde(default)]
    params: toml::Table,
    #[serde(default)]
    start: toml::Table,
    #[serde(default)]
    success: SuccessFile,
    #[serde(default)]
    metrics: MetricsFile,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SuccessFile {
    max_tilt_deg: Option<f64>,
    final_error_m: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MetricsFile {
    hold_capture_m: Option<f64>,
}

/// What the campaign flies.
#[derive(Debug, Clone)]
pub enum Base {
    /// A scenario (any kind).
    Scenario(Box<Scenario>),
    /// A mission flown by the firmware from arming to disarming.
    Mission(Mission),
}

/// What a dispersed key changes.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// A key of the vehicle file.
    Plant {
        /// Section.
        section: String,
        /// Key in the section.
        key: String,
    },
    /// A firmware parameter.
    Param(Param),
    /// The start position (ENU) [m].
    StartPosition,
    /// The start attitude (roll, pitch, yaw) [rad].
    StartEuler,
}

/// One dispersed key.
#[derive(Debug, Clone)]
pub struct Dispersion {
    /// What it changes.
    pub target: Target,
    /// Column name prefix: `plant.<section.key>`, `params.<NAME>`, `start.<key>`.
    pub column: String,
    /// How.
    pub spec: Spec,
    /// What kind of value.
    pub kind: Kind,
    /// The nominal value's components (for relative forms).
    pub nominal: Vec<f64>,
}

/// A validated campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// Name (the file's `name`, else its stem).
    pub name: String,
    /// One line.
    pub description: String,
    /// What it was computed from.
    pub inputs: Inputs,
    /// The base.
    pub base: Base,
    /// The nominal plant: the base vehicle with the scenario's `[plant]` overlay.
    pub vehicle: VehicleParams,
    /// The nominal plant as a TOML table (draws are applied to it).
    pub vehicle_table: toml::Table,
    /// Which vehicle the firmware's model is.
    pub firmware_model: FirmwareModel,
    /// The dispersed keys: `[plant]` then `[params]` then `[start]`, each sorted by key.
    pub dispersions: Vec<Dispersion>,
    /// A run fails when its peak tilt exceeds this [deg].
    pub max_tilt_deg: f64,
    /// Step and legs bases: the end target must be this close at the end [m].
    pub final_error_m: f64,
    /// Radius within which a still target counts as reached, for the hold error [m].
    pub hold_capture_m: f64,
    /// Mission bases: simulated time limit from boot [s].
    pub time_limit_s: f64,
    /// Mission bases: samples per second for the metrics and the CSV.
    pub log_rate_hz: f64,
    /// A sine scenario base: its setpoints' time-only part, computed once for every run
    /// ([`SetpointTable`]; a run whose clock differs computes its own).
    pub setpoints: Option<Arc<SetpointTable>>,
}

/// Read the files a campaign names and resolve the overrides: the campaign file, its base (paths
/// relative to the campaign file's directory; a scenario also by name as `sitl scenario` finds
/// it), the base vehicle (`vehicle`, from `--params`/`--overlay`/`--set`).
pub fn read_inputs(
    path: &Path,
    vehicle: &crate::cli::ParamArgs,
    runs: Option<u64>,
    seed: Option<u64>,
) -> anyhow::Result<Inputs> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).with_context(|| format!("{origin}: cannot read"))?;
    let f = parse_file(&text, &origin)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let (base_origin, base_text) = match (&f.scenario, &f.plan, &f.waypoints) {
        (Some(s), None, None) => scenario_text(s, dir)?,
        (None, Some(p), None) | (None, None, Some(p)) => {
            let file = resolve(dir, p);
            let o = file.display().to_string();
            let t = std::fs::read_to_string(&file)
                .with_context(|| format!("{origin}: base {o}: cannot read"))?;
            (o, t)
        }
        _ => bail!("{origin}: give exactly one base: scenario, plan or waypoints"),
    };
    let params = VehicleParams::load(vehicle)?;
    let mut vehicle_origin = match &vehicle.params {
        Some(p) => p.display().to_string(),
        None => crate::plant::params::BUNDLED_ORIGIN.to_string(),
    };
    for o in &vehicle.overlays {
        vehicle_origin.push_str(&format!(" + {}", o.display()));
    }
    for s in &vehicle.sets {
        vehicle_origin.push_str(&format!(" + --set {s}"));
    }
    let runs = runs
        .or(f.runs)
        .with_context(|| format!("{origin}: no `runs = N` in the file; add it or give --runs N"))?;
    let seed = seed
        .or(f.seed)
        .with_context(|| format!("{origin}: no `seed = S` in the file; add it or give --seed S"))?;
    Ok(Inputs {
        format: MANIFEST_FORMAT,
        campaign_origin: origin,
        campaign_text: text,
        base_origin,
        base_text,
        vehicle_origin,
        vehicle_toml: params.to_toml_string(),
        runs,
        seed,
    })
}

fn resolve(dir: &Path, p: &str) -> PathBuf {
    let p = Path::new(p);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        dir.join(p)
    }
}

/// A scenario's text: a file (relative to the campaign, or as given), params/scenarios/NAME.toml,
/// or a bundled one.
fn scenario_text(name: &str, dir: &Path) -> anyhow::Result<(String, String)> {
    let candidates = [
        resolve(dir, name),
        PathBuf::from(name),
        Path::new("params/scenarios").join(format!("{name}.toml")),
    ];
    for p in candidates {
        if p.is_file() {
            let text = std::fs::read_to_string(&p)
                .with_context(|| format!("{}: cannot read", p.display()))?;
            return Ok((p.display().to_string(), text));
        }
    }
    match BUNDLED.iter().find(|(n, _)| *n == name) {
        Some((n, text)) => Ok((format!("bundled {n}"), (*text).to_string())),
        None => {
            let names: Vec<&str> = BUNDLED.iter().map(|(n, _)| *n).collect();
            bail!(
                "no scenario `{name}` (file, params/scenarios/, bundled: {})",
                names.join(", ")
            )
        }
    }
}

fn parse_file(text: &str, origin: &str) -> anyhow::Result<CampaignFile> {
    toml::from_str(text).map_err(|e| anyhow::anyhow!("{origin}: invalid campaign: {e}"))
}

/// `[plant]` written with quoted keys (`"vehicle.mass_kg" = ...`), sub-tables
/// (`[plant.vehicle]`) or dotted keys, as one flat list of `section.key`: a table under a
/// section's name holds that section's keys, anything else is a key's form.
fn flatten(t: &toml::Table, sections: &toml::Table) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    for (k, v) in t {
        match v {
            Value::Table(sub) if sections.get(k).is_some_and(Value::is_table) => {
                out.extend(sub.iter().map(|(k2, v2)| (format!("{k}.{k2}"), v2.clone())))
            }
            _ => out.push((k.clone(), v.clone())),
        }
    }
    out
}

fn kind_of(v: &Value) -> Option<Kind> {
    match v {
        Value::Float(_) => Some(Kind::Float),
        Value::Integer(_) => Some(Kind::Integer),
        Value::Boolean(_) => Some(Kind::Boolean),
        Value::Array(a) if a.iter().all(|x| x.is_float() || x.is_integer()) => {
            Some(Kind::Array(a.len()))
        }
        _ => None,
    }
}

fn as_numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Float(f) => vec![*f],
        Value::Integer(i) => vec![*i as f64],
        Value::Boolean(b) => vec![f64::from(u8::from(*b))],
        Value::Array(a) => a.iter().flat_map(as_numbers).collect(),
        _ => vec![],
    }
}

impl Campaign {
    /// Build and validate the campaign `inputs` describe. Errors name the file and the key.
    /// Nothing is flown; every draw a bounded distribution can make is checked here.
    pub fn build(inputs: Inputs) -> anyhow::Result<Campaign> {
        let origin = inputs.campaign_origin.clone();
        let f = parse_file(&inputs.campaign_text, &origin)?;
        if inputs.runs == 0 || inputs.runs > 10_000_000 {
            bail!("{origin}: runs must be in 1..=10000000");
        }
        let base_vehicle =
            VehicleParams::from_toml_str(&inputs.vehicle_toml, &inputs.vehicle_origin)?;
        let (base, vehicle) = match (&f.scenario, &f.plan, &f.waypoints) {
            (Some(_), None, None) => {
                let sc = Scenario::from_toml_str(&inputs.base_text, &inputs.base_origin)?;
                let v = sc.vehicle(&base_vehicle)?;
                (Base::Scenario(Box::new(sc)), v)
            }
            (None, Some(_), None) => {
                let plan = plan::read_plan(&inputs.base_text, &inputs.base_origin)?;
                let home = plan.home.unwrap_or(DEFAULT_HOME);
                let items = plan::with_takeoff(plan.mission, (home.0, home.1))?;
                let mission = Mission {
                    items,
                    fence: plan.fence,
                    rally: plan.rally,
                    home,
                };
                (Base::Mission(mission), base_vehicle)
            }
            (None, None, Some(_)) => {
                let home = f
                    .home
                    .map(|h| (h[0], h[1], h[2] as f32))
                    .unwrap_or(DEFAULT_HOME);
                if !(home.0.abs() <= 90.0 && home.1.abs() <= 180.0 && home.2.is_finite()) {
                    bail!("{origin}: home must be [lat, lon, alt] with |lat| <= 90, |lon| <= 180");
                }
                let items = plan::read_waypoint_list(
                    &inputs.base_text,
                    &inputs.base_origin,
                    (home.0, home.1),
                )?;
                let items = plan::with_takeoff(items, (home.0, home.1))?;
                let mission = Mission {
                    items,
                    fence: None,
                    rally: None,
                    home,
                };
                (Base::Mission(mission), base_vehicle)
            }
            _ => bail!("{origin}: give exactly one base: scenario, plan or waypoints"),
        };
        if f.home.is_some() && f.waypoints.is_none() {
            bail!("{origin}: home applies to waypoint lists only (a plan has its own, a scenario none)");
        }
        let vehicle_table: toml::Table = toml::Table::try_from(&vehicle)
            .map_err(|e| anyhow::anyhow!("{origin}: vehicle parameters: {e}"))?;
        let name = f.name.clone().unwrap_or_else(|| {
            Path::new(&origin)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "campaign".into())
        });
        let tolerance = match &base {
            Base::Scenario(s) => match s.trajectory {
                Trajectory::Step { tolerance_m, .. } | Trajectory::Legs { tolerance_m, .. } => {
                    Some(tolerance_m)
                }
                Trajectory::Sine { .. } => None,
            },
            Base::Mission(_) => None,
        };
        let positive = |k: &str, v: Option<f64>, default: f64| -> anyhow::Result<f64> {
            match v {
                None => Ok(default),
                Some(x) if x.is_finite() && x > 0.0 => Ok(x),
                Some(x) => bail!("{origin}: {k} = {x}: must be finite and > 0"),
            }
        };
        let setpoints = match &base {
            Base::Scenario(sc) => {
                let t0_s = sc.start_state(&vehicle).t_s;
                SetpointTable::new(&sc.trajectory, t0_s, vehicle.dt_s(), sc.duration_s)
                    .map(Arc::new)
            }
            Base::Mission(_) => None,
        };
        let mut c = Campaign {
            setpoints,
            name,
            description: f.description.clone(),
            base,
            firmware_model: f.firmware_model,
            dispersions: Vec::new(),
            max_tilt_deg: positive(
                "[success] max_tilt_deg",
                f.success.max_tilt_deg,
                f64::from(Param::FS_ATT_MAX.default_value()),
            )?,
            final_error_m: positive(
                "[success] final_error_m",
                f.success.final_error_m,
                tolerance.unwrap_or(0.25),
            )?,
            hold_capture_m: positive(
                "[metrics] hold_capture_m",
                f.metrics.hold_capture_m,
                tolerance.unwrap_or(0.25),
            )?,
            time_limit_s: positive("time_limit_s", f.time_limit_s, 600.0)?,
            log_rate_hz: positive("log_rate_hz", f.log_rate_hz, 50.0)?,
            vehicle,
            vehicle_table,
            inputs,
        };
        if c.time_limit_s > 36_000.0 || c.log_rate_hz > 1000.0 {
            bail!("{origin}: time_limit_s must be <= 36000 and log_rate_hz <= 1000");
        }
        if matches!(c.base, Base::Scenario(_))
            && (f.time_limit_s.is_some() || f.log_rate_hz.is_some())
        {
            bail!("{origin}: time_limit_s and log_rate_hz apply to mission bases (a scenario has its own)");
        }
        c.dispersions = c.parse_dispersions(&f)?;
        c.check_bounds()?;
        Ok(c)
    }

    fn parse_dispersions(&self, f: &CampaignFile) -> anyhow::Result<Vec<Dispersion>> {
        let origin = &self.inputs.campaign_origin;
        let mut out = Vec::new();
        let mut plant_keys = flatten(&f.plant, &self.vehicle_table);
        plant_keys.sort_by(|a, b| a.0.cmp(&b.0));
        for (key, v) in plant_keys {
            let bad = |why: String| anyhow::anyhow!("{origin}: [plant] \"{key}\": {why}");
            let Some((section, k)) = key.split_once('.') else {
                return Err(bad("expected section.key, e.g. vehicle.mass_kg".into()));
            };
            let Some(reference) = self
                .vehicle_table
                .get(section)
                .and_then(Value::as_table)
                .and_then(|t| t.get(k))
            else {
                let sections: Vec<&str> = self.vehicle_table.keys().map(String::as_str).collect();
                return Err(bad(format!(
                    "no such key in the vehicle file (sections: {})",
                    sections.join(", ")
                )));
            };
            let kind = kind_of(reference).ok_or_else(|| bad("cannot be dispersed".into()))?;
            let spec = dist::parse(&v, kind).map_err(bad)?;
            out.push(Dispersion {
                target: Target::Plant {
                    section: section.into(),
                    key: k.into(),
                },
                column: format!("plant.{key}"),
                spec,
                kind,
                nominal: as_numbers(reference),
            });
        }
        let nominal_fw = self.nominal_firmware()?;
        for (name, v) in &f.params {
            let bad = |why: String| anyhow::anyhow!("{origin}: [params] \"{name}\": {why}");
            let Some(p) = Param::from_name(name) else {
                return Err(bad(
                    "no such firmware parameter (see sitl param-table)".into()
                ));
            };
            if p.group() == Group::Sim {
                return Err(bad(
                    "a SIM_* parameter only mirrors the plant's world: disperse [plant] \
                     environment.* instead"
                        .into(),
                ));
            }
            let spec = dist::parse(v, Kind::Float).map_err(bad)?;
            out.push(Dispersion {
                target: Target::Param(p),
                column: format!("params.{name}"),
                spec,
                kind: Kind::Float,
                nominal: vec![f64::from(nominal_fw.get(p))],
            });
        }
        let (start_p, start_e, floating) = self.nominal_start();
        for (key, v) in &f.start {
            let bad = |why: String| anyhow::anyhow!("{origin}: [start] \"{key}\": {why}");
            let (target, nominal) = match key.as_str() {
                "position_enu_m" => (Target::StartPosition, start_p),
                "euler_rad" => (Target::StartEuler, start_e),
                _ => return Err(bad("no such start key (position_enu_m, euler_rad)".into())),
            };
            let spec = dist::parse(v, Kind::Array(3)).map_err(bad)?;
            if floating && target == Target::StartPosition {
                let z_fixed = match &spec {
                    Spec::Components(c) => c[2].is_fixed(),
                    Spec::Polar { up, .. } => up.is_none(),
                    Spec::Scalar(_) => true,
                };
                if !z_fixed {
                    return Err(bad(
                        "the base starts floating: z is the vehicle's floating altitude and \
                         cannot be dispersed"
                            .into(),
                    ));
                }
            }
            out.push(Dispersion {
                target,
                column: format!("start.{key}"),
                spec,
                kind: Kind::Array(3),
                nominal: nominal.to_vec(),
            });
        }
        Ok(out)
    }

    /// The start the base gives: position, attitude, and whether z is the floating altitude.
    pub fn nominal_start(&self) -> ([f64; 3], [f64; 3], bool) {
        match &self.base {
            Base::Scenario(s) => (s.start_position_enu_m, s.start_euler_rad, s.floating),
            Base::Mission(_) => ([0.0; 3], [0.0; 3], true),
        }
    }

    /// The firmware parameters without dispersions: defaults, the nominal vehicle model, the
    /// scenario's `[params]`.
    pub fn nominal_firmware(&self) -> anyhow::Result<ParamStore> {
        self.firmware_for(&self.vehicle)
    }

    /// The firmware parameters for a run whose plant is `plant`: defaults, the vehicle model the
    /// campaign chooses ([`firmware_model`]), the scenario's `[params]` (campaign `[params]`
    /// draws go on top, by the caller).
    pub fn firmware_for(&self, plant: &VehicleParams) -> anyhow::Result<ParamStore> {
        let mut store = ParamStore::new();
        firmware_model::apply(&mut store, self.firmware_model, &self.vehicle, plant)?;
        if let Base::Scenario(s) = &self.base {
            for (k, v) in &s.params {
                let p = Param::from_name(k).ok_or_else(|| {
                    anyhow::anyhow!("{}: [params] {k}: no such parameter", s.origin)
                })?;
                store
                    .set(p, *v as f32)
                    .map_err(|e| anyhow::anyhow!("{}: [params] {k} = {v}: {e:?}", s.origin))?;
            }
        }
        Ok(store)
    }

    /// Refuse, before any run, a bounded distribution that can draw a value the plant or the
    /// firmware refuses (mass <= 0, a parameter out of its range, a model value the firmware's
    /// table refuses): each extreme is tried with every other key nominal.
    fn check_bounds(&self) -> anyhow::Result<()> {
        let origin = &self.inputs.campaign_origin;
        for d in &self.dispersions {
            let parts = d.spec.parts();
            let extremes: Vec<Option<Vec<f64>>> = parts
                .iter()
                .enumerate()
                .map(|(i, p)| p.extremes(d.nominal.get(i).copied().unwrap_or(0.0)))
                .collect();
            let section = match &d.target {
                Target::Plant { .. } => "plant",
                Target::Param(_) => "params",
                _ => "start",
            };
            let key = d.column.split_once('.').map(|x| x.1).unwrap_or(&d.column);
            for (i, ex) in extremes.iter().enumerate() {
                let Some(ex) = ex else { continue };
                for x in ex {
                    if !x.is_finite() {
                        bail!("{origin}: [{section}] \"{key}\": can draw {x}");
                    }
                    let mut drawn: Vec<f64> = parts
                        .iter()
                        .enumerate()
                        .map(|(j, p)| {
                            p.extremes(d.nominal.get(j).copied().unwrap_or(0.0))
                                .and_then(|e| e.first().copied())
                                .unwrap_or_else(|| d.nominal.get(j).copied().unwrap_or(0.0))
                        })
                        .collect();
                    drawn[i] = *x;
                    let value = d.spec.combine(&drawn);
                    if let Err(why) = self.try_value(d, &value) {
                        bail!(
                            "{origin}: [{section}] \"{key}{}\": can draw {x}, which is refused: {why}",
                            d.spec.suffixes()[i]
                        );
                    }
                }
            }
        }
        Ok(())
    }

    /// Whether `value` for `d` alone (everything else nominal) is accepted.
    fn try_value(&self, d: &Dispersion, value: &[f64]) -> Result<(), String> {
        match &d.target {
            Target::Plant { .. } => {
                let v = self.plant_with(&[(d, value.to_vec())])?;
                self.firmware_for(&v)
                    .map(|_| ())
                    .map_err(|e| format!("{e:#}"))
            }
            Target::Param(p) => {
                if p.def().accepts(value[0] as f32) {
                    Ok(())
                } else {
                    let def = p.def();
                    Err(format!("{p} must be in [{}, {}]", def.min, def.max))
                }
            }
            Target::StartPosition | Target::StartEuler => Ok(()),
        }
    }

    /// The nominal plant with the drawn values of plant keys; the error says which rule broke.
    pub fn plant_with(&self, drawn: &[(&Dispersion, Vec<f64>)]) -> Result<VehicleParams, String> {
        let mut t = self.vehicle_table.clone();
        for (d, value) in drawn {
            let Target::Plant { section, key } = &d.target else {
                continue;
            };
            let v = match d.kind {
                Kind::Float => Value::Float(value[0]),
                Kind::Integer => Value::Integer(value[0] as i64),
                Kind::Boolean => Value::Boolean(value[0] != 0.0),
                Kind::Array(_) => Value::Array(value.iter().map(|x| Value::Float(*x)).collect()),
            };
            if let Some(Value::Table(s)) = t.get_mut(section) {
                s.insert(key.clone(), v);
            }
        }
        let mut params: VehicleParams = Value::Table(t).try_into().map_err(|e| format!("{e}"))?;
        params.validate().map_err(|e| match e {
            crate::plant::ParamsError::Invalid {
                key, value, rule, ..
            } => format!("{key} = {value} {rule}"),
            other => other.to_string(),
        })?;
        params
            .load_table()
            .map_err(|e| format!("surface.table = {:?}: {e}", params.surface.table))?;
        Ok(params)
    }

    /// The runs.csv column names of the drawn values, in order.
    pub fn columns(&self) -> Vec<String> {
        self.dispersions
            .iter()
            .flat_map(|d| {
                d.spec
                    .suffixes()
                    .into_iter()
                    .map(move |s| format!("{}{s}", d.column))
            })
            .collect()
    }

    /// The base's name for people (scenario name or mission file).
    pub fn base_name(&self) -> String {
        match &self.base {
            Base::Scenario(s) => format!("scenario {}", s.name),
            Base::Mission(m) => format!(
                "mission {} ({} items)",
                self.inputs.base_origin,
                m.items.len()
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn inputs(text: &str) -> Inputs {
        let sc = BUNDLED.iter().find(|(n, _)| *n == "water-step").unwrap().1;
        Inputs {
            format: MANIFEST_FORMAT,
            campaign_origin: "t.toml".into(),
            campaign_text: text.into(),
            base_origin: "bundled water-step".into(),
            base_text: sc.into(),
            vehicle_origin: "bundled".into(),
            vehicle_toml: VehicleParams::chen2019().to_toml_string(),
            runs: 4,
            seed: 1,
        }
    }

    const HEAD: &str = "scenario = \"water-step\"\nruns = 4\nseed = 1\n";

    #[test]
    fn the_issue_example_builds_with_columns_in_order() {
        let text = format!(
            "{HEAD}[plant]\n\"vehicle.mass_kg\" = {{ normal = [1.2, 0.05] }}\n\
             \"vehicle.volume_m3\" = {{ uniform = [1.9e-3, 2.1e-3] }}\n\
             \"medium.rho_water_kg_m3\" = {{ choice = [1000.0, 1025.0] }}\n\
             \"medium.cd_water\" = 0.9\n\
             \"environment.current_enu_m_s\" = {{ speed = {{ uniform = [0.0, 0.3] }}, toward_deg = {{ uniform = [0.0, 360.0] }} }}\n\
             [params]\n\"SMC_WZ_LAM\" = {{ uniform = [3.0, 5.0] }}\n\
             [start]\nposition_enu_m = [{{ uniform = [-0.5, 0.5] }}, 0.0, 0.0]\n"
        );
        let c = Campaign::build(inputs(&text)).unwrap();
        assert_eq!(
            c.columns(),
            [
                "plant.environment.current_enu_m_s.speed",
                "plant.environment.current_enu_m_s.toward_deg",
                "plant.medium.cd_water",
                "plant.medium.rho_water_kg_m3",
                "plant.vehicle.mass_kg",
                "plant.vehicle.volume_m3",
                "params.SMC_WZ_LAM",
                "start.position_enu_m[0]",
                "start.position_enu_m[1]",
                "start.position_enu_m[2]",
            ]
        );
        assert_eq!(c.firmware_model, FirmwareModel::Nominal);
        // sub-table spelling is the same key
        let t2 = format!("{HEAD}[plant.vehicle]\nmass_kg = {{ normal = [1.2, 0.05] }}\n");
        assert_eq!(
            Campaign::build(inputs(&t2)).unwrap().columns(),
            ["plant.vehicle.mass_kg"]
        );
    }

    #[test]
    fn every_bad_input_is_refused_naming_the_file_and_key() {
        for (body, why) in [
            ("[plant]\n\"vehicle.mas_kg\" = 1.0\n", "t.toml: [plant] \"vehicle.mas_kg\": no such key"),
            ("[plant]\n\"mass_kg\" = 1.0\n", "[plant] \"mass_kg\": expected section.key"),
            ("[params]\n\"NOPE\" = 1.0\n", "t.toml: [params] \"NOPE\": no such firmware parameter"),
            ("[params]\n\"SIM_WIND_E\" = 1.0\n", "[params] \"SIM_WIND_E\": a SIM_*"),
            ("[plant]\n\"vehicle.mass_kg\" = { normal = [1.2, -0.1] }\n", "\"vehicle.mass_kg\": normal: sd = -0.1 < 0"),
            ("[plant]\n\"vehicle.mass_kg\" = { uniform = [1.3, 1.1] }\n", "\"vehicle.mass_kg\": uniform: lo = 1.3 > hi = 1.1"),
            ("[plant]\n\"vehicle.mass_kg\" = { choice = [] }\n", "\"vehicle.mass_kg\": choice is empty"),
            ("[plant]\n\"vehicle.mass_kg\" = { uniform = [-0.1, 1.2] }\n", "\"vehicle.mass_kg\": can draw -0.1, which is refused: vehicle.mass_kg = -0.1 must be finite and > 0"),
            ("[plant]\n\"vehicle.mass_kg\" = { uniform = [-1.5, 0.0], relative = true }\n", "can draw -0.6"),
            ("[params]\n\"SMC_WZ_LAM\" = { uniform = [-3.0, 5.0] }\n", "[params] \"SMC_WZ_LAM\": can draw -3, which is refused"),
            ("[start]\nposition_enu_m = [0.0, 0.0, { uniform = [0.0, 1.0] }]\n", "starts floating"),
            ("[start]\nvelocity = [0.0, 0.0, 0.0]\n", "[start] \"velocity\": no such start key"),
            ("[plant]\n\"environment.seed\" = 1.5\n", "whole-number"),
            ("bogus = 1\n", "t.toml: invalid campaign"),
            ("[success]\nmax_tilt_deg = -1.0\n", "max_tilt_deg = -1"),
            ("plan = \"x.plan\"\n", "exactly one base"),
        ] {
            let e = Campaign::build(inputs(&format!("{HEAD}{body}"))).unwrap_err();
            let e = format!("{e:#}");
            assert!(e.contains(why), "{body}: {e}");
        }
        let mut i = inputs(HEAD);
        i.runs = 0;
        assert!(format!("{:#}", Campaign::build(i).unwrap_err()).contains("runs"));
    }

    #[test]
    fn seed_and_runs_from_the_command_line_and_the_real_typo_reported() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        let vehicle = crate::cli::ParamArgs::default();
        // No seed in the file: --seed gives it; without, the error says how.
        std::fs::write(&path, "scenario = \"water-step\"\nruns = 2\n").unwrap();
        let i = read_inputs(&path, &vehicle, None, Some(7)).unwrap();
        assert_eq!((i.runs, i.seed), (2, 7));
        let e = format!(
            "{:#}",
            read_inputs(&path, &vehicle, None, None).unwrap_err()
        );
        assert!(e.contains("--seed S"), "{e}");
        // A misspelled key is the error, not a missing seed.
        std::fs::write(&path, "scenario = \"water-step\"\nruns = 2\nsed = 1\n").unwrap();
        let e = format!(
            "{:#}",
            read_inputs(&path, &vehicle, None, Some(1)).unwrap_err()
        );
        assert!(e.contains("sed"), "{e}");
    }

    #[test]
    fn a_model_the_firmware_refuses_is_caught_before_any_run() {
        // With the firmware's model following the plant, a mass the VEH_MASS range refuses.
        let text = format!(
            "{HEAD}firmware_model = \"plant\"\n[plant]\n\"vehicle.mass_kg\" = {{ uniform = [1.0, 1.0e6] }}\n"
        );
        let e = format!("{:#}", Campaign::build(inputs(&text)).unwrap_err());
        assert!(e.contains("VEH_MASS"), "{e}");
        // The nominal model does not follow the plant: accepted.
        let text = format!("{HEAD}[plant]\n\"vehicle.mass_kg\" = {{ uniform = [1.0, 1.0e6] }}\n");
        Campaign::build(inputs(&text)).unwrap();
    }
}
