//! Headless closed-loop scenarios (`sitl scenario NAME`).

/// Arguments of `sitl scenario`.
#[derive(clap::Args, Debug)]
pub struct ScenarioArgs {
    #[command(flatten)]
    pub params: crate::cli::ParamArgs,
}

/// Run `sitl scenario`.
pub fn main(_args: ScenarioArgs) -> anyhow::Result<()> {
    anyhow::bail!("scenario: not implemented yet")
}
