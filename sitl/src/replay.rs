//! Open-loop replay: rotor and arm commands from CSV through the plant, states to CSV.

/// Arguments of `sitl replay`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    #[command(flatten)]
    pub params: crate::cli::ParamArgs,
}

/// Run `sitl replay`.
pub fn main(_args: ReplayArgs) -> anyhow::Result<()> {
    anyhow::bail!("replay: not implemented yet")
}
