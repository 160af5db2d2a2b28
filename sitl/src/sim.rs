//! The lock-step simulation loop of the MAVLink vehicle (`sitl run`).

/// Arguments of `sitl run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub params: crate::cli::ParamArgs,
}

/// Run `sitl run`.
pub fn main(_args: RunArgs) -> anyhow::Result<()> {
    anyhow::bail!("run: not implemented yet")
}
