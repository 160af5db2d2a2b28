//! The `sitl scenario NAME|FILE [--out DIR] [--no-plots]` command: load the scenario and the
//! vehicle parameters, fly it streaming `NAME.csv`, write `summary.txt` and the PNG plots.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::file::Scenario;
use super::fly::{run_to_csv, Run, RunOptions};
use super::record::Sample;
use super::trajectory::Trajectory;
use crate::plant::VehicleParams;
use crate::plot;
use crate::sim::state_csv::StateCsv;

/// Arguments of `sitl scenario`.
#[derive(clap::Args, Debug)]
pub struct ScenarioArgs {
    /// Scenario name (params/scenarios/NAME.toml, or a bundled one) or a path to a TOML file.
    pub scenario: String,
    /// Output directory (default: out/scenarios/NAME).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    #[command(flatten)]
    pub params: crate::cli::ParamArgs,
    /// The vehicle model the firmware flies with: `plant` (from the plant's parameters, after the
    /// scenario's `[plant]` and the flags) or `nominal` (the bundled vehicle's) [default: the
    /// scenario's `firmware_model`, else plant]. The scenario's `[params]` VEH_* keys still win.
    #[arg(long, value_enum)]
    pub firmware_model: Option<crate::bridge::FirmwareModel>,
    /// Fly the paper's laws as printed (SMC_A_ROBUST = SMC_W_ROBUST = 0, over the scenario's
    /// `[params]`): the robust extension off in both media (docs/control.md).
    #[arg(long)]
    pub paper_laws: bool,
    /// Then show the flown scenario in the browser's 3D view on ADDR:PORT until Ctrl-C (it flies
    /// faster than real time, so the page plays its CSV back; docs/view.md) [default when given
    /// without a value: 127.0.0.1:8080].
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1,
          default_missing_value = crate::view::DEFAULT_ADDR)]
    pub view: Option<std::net::SocketAddr>,
    /// Processor in the loop: the flight controller in the firmware-pil image in QEMU's
    /// STM32F405, checked step for step against the host build (docs/pil.md).
    #[arg(long)]
    pub pil: bool,
}

/// Run `sitl scenario`.
pub fn main(args: ScenarioArgs) -> anyhow::Result<()> {
    let mut scenario = Scenario::load(&args.scenario)?;
    if let Some(m) = args.firmware_model {
        scenario.firmware_model = m;
    }
    if args.paper_laws {
        scenario.use_paper_laws();
    }
    let base = VehicleParams::load(&args.params)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out/scenarios").join(&scenario.name));
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create", out.display()))?;
    let csv = out.join(format!("{}.csv", scenario.name));
    let vehicle = scenario.vehicle(&base)?;
    let sea = vehicle.surface.resolve(vehicle.environment.seed);
    if !sea.is_empty() {
        // The drawn components: `[surface] model = "components"`, `table = ".../waves.csv"`
        // flies this sea again.
        let path = out.join("waves.csv");
        crate::plant::surface::write_table(&path, &sea)
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    let file =
        std::fs::File::create(&csv).with_context(|| format!("{}: cannot create", csv.display()))?;
    let mut rows =
        StateCsv::new(file).with_context(|| format!("{}: cannot write", csv.display()))?;
    let wall = std::time::Instant::now();
    let opts = RunOptions {
        record: true,
        progress: true,
    };
    let (run, budget) = if args.pil {
        let (run, b) = super::fly::run_to_csv_pil(&scenario, &base, opts, Some(&mut rows))?;
        (run, Some(b))
    } else {
        (run_to_csv(&scenario, &base, opts, &mut rows)?, None)
    };
    let elapsed = wall.elapsed().as_secs_f64();
    rows.into_inner()
        .and_then(|f| f.sync_all())
        .with_context(|| format!("{}: cannot write", csv.display()))?;
    let mut text = format!(
        "scenario            {} ({})\nsimulated           {:.1} s in {:.3} s wall ({:.0}x real time, with logging)\n",
        scenario.name,
        scenario.description,
        scenario.duration_s,
        elapsed,
        scenario.duration_s / elapsed.max(1e-9)
    );
    text.push_str(&run.summary.text(run.weight_n));
    text.push_str("events:\n");
    for (t, e) in &run.events {
        let _ = writeln!(text, "  {t:8.3} s  {e}");
    }
    if let Some(b) = &budget {
        text.push_str(&b.text());
    }
    std::fs::write(out.join("summary.txt"), &text)?;
    print!("{text}");
    println!("csv                 {}", csv.display());
    if !args.no_plots {
        for p in plot::plot_all(&plot_series(&run), &out)? {
            println!("plot                {}", p.display());
        }
    }
    if let Some(addr) = args.view {
        let vehicle = scenario.vehicle(&base)?;
        let server = crate::view::start_recording(addr, &csv, &vehicle)?;
        crate::view::say(format_args!("view http://{}/", server.local_addr()));
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .context("cannot start a runtime to wait for Ctrl-C")?
            .block_on(crate::view::wait_for_stop());
    }
    Ok(())
}

/// The run as the plots' plain series.
pub fn plot_series(run: &Run) -> plot::Series {
    series_of(
        &run.scenario.name,
        &run.samples,
        ideal_path(run),
        run.weight_n,
        run.layer_eps_m,
    )
}

/// Logged samples as the plots' plain series, with the reference path `ideal_path_enu_m` and the
/// vehicle's weight and layer half-thickness (also used by `sitl campaign --rerun` for mission runs).
pub fn series_of(
    name: &str,
    s: &[Sample],
    ideal_path_enu_m: Vec<[f64; 3]>,
    weight_n: f64,
    layer_eps_m: f64,
) -> plot::Series {
    plot::Series {
        name: name.to_string(),
        t_s: s.iter().map(|x| x.t_s).collect(),
        position_enu_m: s.iter().map(|x| x.position_enu_m).collect(),
        target_enu_m: s.iter().map(|x| x.target_enu_m).collect(),
        ideal_path_enu_m,
        euler_rad: s.iter().map(|x| x.euler_rad).collect(),
        attitude_sp_rad: s.iter().map(|x| x.attitude_sp_rad).collect(),
        effort: s.iter().map(|x| x.effort).collect(),
        rotor_omega_rad_s: s.iter().map(|x| x.rotor_omega_rad_s).collect(),
        arm_angle_rad: s.iter().map(|x| x.arm_angle_rad).collect(),
        mode_number: s.iter().map(|x| x.mode.number()).collect(),
        weight_n,
        vertical_speed_m_s: s.iter().map(|x| x.velocity_enu_m_s[2]).collect(),
        ks: s.iter().map(|x| x.ks).collect(),
        layer_eps_m,
    }
}

/// The ideal path: the straight line for a step, the base trajectory for a sine, the waypoint
/// polyline for legs.
fn ideal_path(run: &Run) -> Vec<[f64; 3]> {
    match &run.scenario.trajectory {
        Trajectory::Step { target_enu_m, .. } => {
            let o = run.start_enu_m;
            (0..=50)
                .map(|i| {
                    let k = i as f64 / 50.0;
                    [0, 1, 2].map(|j| o[j] + k * (target_enu_m[j] - o[j]))
                })
                .collect()
        }
        Trajectory::Sine { .. } => run.samples.iter().map(|s| s.ideal_enu_m).collect(),
        Trajectory::Legs {
            waypoints_enu_m, ..
        } => waypoints_enu_m.clone(),
    }
}
