//! Parameter flags shared by every subcommand, and `sitl params`.

use std::path::PathBuf;

use crate::plant::{ParamSources, VehicleParams};

/// Which vehicle parameters to load: a base TOML file, optional overlays, `--set key=value`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ParamArgs {
    /// Vehicle parameter file [default: the bundled params/chen2019.toml, compiled in].
    #[arg(long = "params", value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// TOML files layered on top of --params, in order (partial: only the keys they change).
    #[arg(long = "overlay", value_name = "FILE")]
    pub overlays: Vec<PathBuf>,
    /// Override one value, e.g. --set vehicle.mass_kg=1.3 (value parsed as TOML; repeatable,
    /// applied last, in order).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub sets: Vec<String>,
}

impl ParamArgs {
    /// Load and validate the parameters these flags name.
    pub fn load(&self) -> Result<VehicleParams, crate::plant::ParamsError> {
        VehicleParams::load(self)
    }
}

/// The flags as the plant's plain description of where parameters come from.
impl From<&ParamArgs> for ParamSources {
    fn from(a: &ParamArgs) -> ParamSources {
        ParamSources {
            base: a.params.clone(),
            overlays: a.overlays.clone(),
            sets: a.sets.clone(),
        }
    }
}

/// Arguments of `sitl params`.
#[derive(clap::Args, Debug)]
pub struct PrintParamsArgs {
    #[command(flatten)]
    pub params: ParamArgs,
}

/// `sitl params`: print the effective vehicle parameters (after overlays and --set) as TOML.
pub fn print_params(args: PrintParamsArgs) -> anyhow::Result<()> {
    let params = VehicleParams::load(&args.params)?;
    print!("{}", effective_toml(&args.params, &params));
    Ok(())
}

/// The effective parameters as a complete TOML file, headed by where they came from.
pub fn effective_toml(args: &ParamArgs, params: &VehicleParams) -> String {
    let mut out = String::from("# Effective vehicle parameters. Base: ");
    match &args.params {
        Some(p) => out.push_str(&p.display().to_string()),
        None => out.push_str(crate::plant::params::BUNDLED_ORIGIN),
    }
    out.push('\n');
    for o in &args.overlays {
        out.push_str(&format!("# overlay: {}\n", o.display()));
    }
    for s in &args.sets {
        out.push_str(&format!("# --set {s}\n"));
    }
    out.push('\n');
    out.push_str(&params.to_toml_string());
    out
}
