//! Parameter flags shared by every subcommand.

use std::path::PathBuf;

/// Which vehicle parameters to load: a base TOML file, optional overlays, `--set key=value`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ParamArgs {
    /// Vehicle parameter file.
    #[arg(
        long = "params",
        value_name = "FILE",
        default_value = "params/chen2019.toml"
    )]
    pub params: PathBuf,
    /// TOML files layered on top of --params, in order.
    #[arg(long = "overlay", value_name = "FILE")]
    pub overlays: Vec<PathBuf>,
    /// Override one value, e.g. --set vehicle.mass_kg=1.3 (repeatable, applied last).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// Arguments of `sitl params`.
#[derive(clap::Args, Debug)]
pub struct PrintParamsArgs {
    #[command(flatten)]
    pub params: ParamArgs,
}

/// `sitl params`: print the effective vehicle parameters (after overlays and --set) as TOML.
pub fn print_params(_args: PrintParamsArgs) -> anyhow::Result<()> {
    anyhow::bail!("params: not implemented yet")
}
