//! `sitl`: the host binary. Subcommands: `run` (the MAVLink vehicle), `replay` (open loop),
//! `scenario` (closed loop, headless), `params` (print the effective vehicle parameters),
//! `param-table` (print the firmware's parameter table), `campaign` (Monte Carlo campaigns).

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "sitl",
    version,
    about = "SITL of the hybrid aerial-underwater quadrotor"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the MAVLink vehicle: firmware-core against the plant in lock-step, over UDP.
    Run(sitl::sim::RunArgs),
    /// Replay rotor and arm commands open loop through the plant.
    Replay(sitl::replay::ReplayArgs),
    /// Fly a closed-loop scenario from params/scenarios/ headless, faster than real time.
    Scenario(sitl::scenario::ScenarioArgs),
    /// Print the effective vehicle parameters (after overlays and --set) as TOML.
    Params(sitl::cli::PrintParamsArgs),
    /// Print the firmware's parameter table (names, types, defaults, ranges, units, docs).
    ParamTable(sitl::param_table::ParamTableArgs),
    /// Fly a Monte Carlo campaign of dispersed runs (docs/campaigns.md); rerun or merge one.
    Campaign(sitl::campaign::CampaignArgs),
    /// Watch a state CSV in the browser's 3D view (play, pause, speed, scrub).
    View(sitl::view::ViewArgs),
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => sitl::sim::main(args),
        Command::Replay(args) => sitl::replay::main(args),
        Command::Scenario(args) => sitl::scenario::main(args),
        Command::Params(args) => sitl::cli::print_params(args),
        Command::ParamTable(args) => sitl::param_table::main(args),
        Command::Campaign(args) => sitl::campaign::main(args),
        Command::View(args) => sitl::view::main(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
