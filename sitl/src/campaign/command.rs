//! `sitl campaign`: fly a campaign locally on all cores (or one shard of it), rerun one of its
//! runs with full logs, or merge shard directories.
//!
//! ```text
//! sitl campaign CAMPAIGN.toml [--runs N] [--seed S] [--jobs J] [--shard I/N] --out DIR
//!               [--resume] [--keep-logs] [--no-plots] [--params F --overlay F --set K=V]
//! sitl campaign --rerun DIR --run I [--out DIR2] [--no-plots]
//! sitl campaign --merge SHARD_DIR... --out DIR [--no-plots]
//! sitl campaign --print-plan FILE.plan
//! ```
//!
//! Rows are appended to `DIR/runs.csv` as runs finish (and flushed), so Ctrl-C keeps every
//! finished run and `--resume` flies only the missing ones; when all are done the file is
//! rewritten sorted by run, which makes it byte-identical whatever `--jobs` and `--shard` were.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Instant;

use anyhow::{bail, Context};

use super::file::{Campaign, Inputs};
use super::rows::{self, Table};
use super::{plots, report};
use crate::plot;
use crate::sim::state_csv::StateCsv;

/// Arguments of `sitl campaign`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct CampaignArgs {
    /// The campaign file (params/campaigns/NAME.toml); with --merge, the shard directories.
    #[arg(value_name = "CAMPAIGN.toml|SHARD_DIR")]
    pub inputs: Vec<PathBuf>,
    /// Number of runs, 1..=10000000 [default: the file's].
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = parse_runs)]
    pub runs: Option<u64>,
    /// Seed of the draws [default: the file's].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Runs flown at once [default: every core].
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Fly only the runs with i mod N == I - 1 (1 <= I <= N).
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(u64, u64)>,
    /// Output directory (runs.csv, summary.json, summary.md, PNGs); for --rerun, where the run's
    /// CSV and plots go [default: DIR/rerun-I].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue the campaign in --out: fly only the runs runs.csv lacks.
    #[arg(long)]
    pub resume: bool,
    /// Also write every run's state CSV to DIR/logs/ (off: memory and disk stay bounded).
    #[arg(long)]
    pub keep_logs: bool,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Fly one run of the campaign in DIR again, with its state CSV, summary and plots.
    #[arg(long, value_name = "DIR")]
    pub rerun: Option<PathBuf>,
    /// The run to fly again (with --rerun).
    #[arg(long, value_name = "I")]
    pub run: Option<u64>,
    /// Merge the shard directories given as arguments into --out (rows and summary as a local
    /// run writes them).
    #[arg(long)]
    pub merge: bool,
    /// Print the items a QGroundControl .plan gives a mission base (mission, geofence, rally
    /// points, home, notes; as gcs-scripts' `uauv.mission.load_plan` reads them) and exit.
    #[arg(long, value_name = "FILE.plan")]
    pub print_plan: Option<PathBuf>,
    #[command(flatten)]
    pub params: crate::cli::ParamArgs,
}

/// `I/N` with 1 <= I <= N.
pub fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let bad = || format!("--shard {s:?}: expected I/N with 1 <= I <= N, e.g. 2/4");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n) = (
        i.trim().parse::<u64>().map_err(|_| bad())?,
        n.trim().parse::<u64>().map_err(|_| bad())?,
    );
    if i == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

/// A run count in 1..=10000000 (negative numbers reach here to be refused clearly).
pub fn parse_runs(s: &str) -> Result<u64, String> {
    match s.trim().parse::<i128>() {
        Ok(n) if (1..=10_000_000).contains(&n) => Ok(n as u64),
        Ok(n) => Err(format!("{n} runs: give 1 to 10000000")),
        Err(_) => Err(format!("{s:?} is not a whole number of runs")),
    }
}

/// `DIR/campaign.json`: the inputs, the shard, the command line.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// What the campaign is computed from.
    pub inputs: Inputs,
    /// The shard this directory holds (None: all runs).
    pub shard: Option<(u64, u64)>,
    /// The sitl version that wrote it.
    pub sitl_version: String,
}

impl Manifest {
    fn read(dir: &Path) -> anyhow::Result<Manifest> {
        let p = dir.join("campaign.json");
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("{}: cannot read", p.display()))?;
        serde_json::from_str(&text)
            .with_context(|| format!("{}: not a campaign record", p.display()))
    }

    fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let p = dir.join("campaign.json");
        let text = serde_json::to_string_pretty(self).context("campaign.json")?;
        write_atomic(&p, text.as_bytes())
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("{}: cannot write", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write", path.display()))
}

/// Run `sitl campaign`, with Ctrl-C stopping it cleanly.
pub fn main(args: CampaignArgs) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    watch_ctrl_c(stop.clone());
    execute(&args, &stop)
}

/// `sitl campaign` with an external stop flag (tests set it to interrupt a campaign).
pub fn execute(args: &CampaignArgs, stop: &AtomicBool) -> anyhow::Result<()> {
    if let Some(path) = &args.print_plan {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("{origin}: cannot read the plan: {e}"))?;
        print!("{}", super::plan::read_plan(&text, &origin)?.listing());
        return Ok(());
    }
    if let Some(dir) = &args.rerun {
        let run = args.run.context("--rerun needs --run I")?;
        return rerun(dir, run, args.out.as_deref(), args.no_plots);
    }
    if args.run.is_some() {
        bail!("--run needs --rerun DIR");
    }
    let out = args.out.clone().context("--out DIR is required")?;
    if args.merge {
        if args.inputs.is_empty() {
            bail!("--merge needs the shard directories");
        }
        return merge(&args.inputs, &out, args.no_plots);
    }
    let [file] = args.inputs.as_slice() else {
        bail!("give one campaign file (or --merge with shard directories)");
    };
    let inputs = super::file::read_inputs(file, &args.params, args.runs, args.seed)?;
    let campaign = Campaign::build(inputs)?;
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    let opts = LocalOptions {
        jobs,
        shard: args.shard,
        resume: args.resume,
        keep_logs: args.keep_logs,
        plots: !args.no_plots && args.shard.is_none(),
        progress: true,
    };
    fly_local(&campaign, &out, &opts, stop)
}

/// How [`fly_local`] runs.
#[derive(Debug, Clone, Copy)]
pub struct LocalOptions {
    /// Runs at once.
    pub jobs: usize,
    /// Only this shard.
    pub shard: Option<(u64, u64)>,
    /// Continue a campaign already in the directory.
    pub resume: bool,
    /// Every run's state CSV in DIR/logs/.
    pub keep_logs: bool,
    /// Draw the PNGs at the end.
    pub plots: bool,
    /// Show a progress bar (hidden when stderr is not a terminal) and print the headline.
    pub progress: bool,
}

/// Fly `campaign` (or a shard) into `out` with `opts.jobs` threads; `stop` ends it early (the
/// finished rows stay).
pub fn fly_local(
    campaign: &Campaign,
    out: &Path,
    opts: &LocalOptions,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    let wall = Instant::now();
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let manifest = Manifest {
        inputs: campaign.inputs.clone(),
        shard: opts.shard,
        sitl_version: env!("CARGO_PKG_VERSION").to_string(),
    };
    let csv_path = out.join("runs.csv");
    let header = rows::header(&campaign.columns());
    let mut table = Table {
        header: header.clone(),
        ..Table::default()
    };
    if opts.resume {
        let old = Manifest::read(out)
            .with_context(|| format!("--resume: {} holds no campaign", out.display()))?;
        if !old.inputs.same_campaign(&manifest.inputs) || old.shard != manifest.shard {
            bail!(
                "--resume: {} holds a different campaign (other files, runs, seed or shard); \
                 use another --out",
                out.display()
            );
        }
        if csv_path.exists() {
            let text = std::fs::read_to_string(&csv_path)
                .with_context(|| format!("{}: cannot read", csv_path.display()))?;
            table = Table::parse(&text, &csv_path.display().to_string())?;
            if table.header != header {
                bail!("{}: its header is not this campaign's", csv_path.display());
            }
        }
    } else if out.join("campaign.json").exists() || csv_path.exists() {
        bail!(
            "{} already holds a campaign: --resume continues it, or choose another --out",
            out.display()
        );
    }
    manifest.write(out)?;
    // Start the file from the complete rows (drops a row cut off by a kill).
    write_atomic(&csv_path, table.text().as_bytes())?;
    let (i, n) = opts.shard.unwrap_or((1, 1));
    let todo: Vec<u64> = (0..campaign.inputs.runs)
        .filter(|r| r % n == i - 1 && !table.rows.contains_key(r))
        .collect();
    let planned = (0..campaign.inputs.runs).filter(|r| r % n == i - 1).count() as u64;
    if opts.keep_logs {
        std::fs::create_dir_all(out.join("logs"))?;
    }
    let mut file = std::fs::OpenOptions::new()
        .append(true)
        .open(&csv_path)
        .with_context(|| format!("{}: cannot write", csv_path.display()))?;
    let bar = progress_bar(opts.progress, planned, planned - todo.len() as u64);
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::sync_channel::<(u64, String, f64)>(2 * opts.jobs);
    let logs = opts.keep_logs.then(|| out.join("logs"));
    let mut simulated = 0.0;
    let mut write_error = None;
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.min(todo.len().max(1)) {
            let tx = tx.clone();
            let (todo, next, logs) = (&todo, &next, &logs);
            scope.spawn(move || loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&run) = todo.get(k) else { break };
                let result = match logs {
                    Some(dir) => fly_with_log(campaign, run, dir),
                    None => {
                        campaign
                            .fly_run(run, None::<&mut StateCsv<std::io::Sink>>, false)
                            .0
                    }
                };
                if tx
                    .send((run, rows::row(&result), result.simulated_s))
                    .is_err()
                {
                    break;
                }
            });
        }
        drop(tx);
        for (run, line, sim) in rx {
            if write_error.is_none() {
                if let Err(e) = writeln!(file, "{line}").and_then(|()| file.flush()) {
                    write_error = Some(e);
                    stop.store(true, Ordering::Relaxed);
                }
            }
            table.rows.insert(run, line);
            simulated += sim;
            bar.inc(1);
        }
    });
    bar.finish_and_clear();
    if let Some(e) = write_error {
        bail!("{}: cannot write: {e}", csv_path.display());
    }
    let done = table.rows.len() as u64;
    let wall_s = wall.elapsed().as_secs_f64();
    let flown_s = wall_s;
    if done < planned {
        println!(
            "interrupted: {done} of {planned} runs in {}; continue with --resume",
            csv_path.display()
        );
        bail!("campaign interrupted");
    }
    write_atomic(&csv_path, table.text().as_bytes())?;
    finish(
        campaign,
        &manifest,
        &table,
        out,
        wall_s,
        opts.plots,
        opts.progress,
    )?;
    if simulated > 0.0 && opts.progress {
        println!(
            "flown {} runs, {simulated:.0} s simulated in {flown_s:.2} s wall ({:.0}x real time, {} jobs)",
            todo.len(),
            simulated / flown_s.max(1e-9),
            opts.jobs
        );
    }
    Ok(())
}

/// summary.json, summary.md and the plots of a complete `table`; prints the headline.
fn finish(
    campaign: &Campaign,
    manifest: &Manifest,
    table: &Table,
    out: &Path,
    wall_s: f64,
    draw: bool,
    talk: bool,
) -> anyhow::Result<()> {
    let (i, n) = manifest.shard.unwrap_or((1, 1));
    let meta = report::Meta {
        name: campaign.name.clone(),
        base: campaign.base_name(),
        planned: (0..campaign.inputs.runs).filter(|r| r % n == i - 1).count() as u64,
        seed: campaign.inputs.seed,
        firmware_model: format!("{:?}", campaign.firmware_model).to_lowercase(),
        wall_s,
        dir: out.display().to_string(),
    };
    let summary = report::json(table, &meta);
    let plots = if draw {
        plots::plot_all(table, out)?
    } else {
        Vec::new()
    };
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    write_atomic(
        &out.join("summary.md"),
        report::markdown(table, &meta, &summary, &plots).as_bytes(),
    )?;
    if !talk {
        return Ok(());
    }
    let w = &summary["success_rate_wilson95"];
    println!(
        "campaign {}: {} of {} runs succeeded ({:.1} %, 95 % interval {:.1}-{:.1} %)",
        campaign.name,
        summary["successes"],
        summary["runs"],
        summary["success_rate"].as_f64().unwrap_or(0.0) * 100.0,
        w[0].as_f64().unwrap_or(0.0) * 100.0,
        w[1].as_f64().unwrap_or(1.0) * 100.0
    );
    println!("wrote {}", out.join("summary.md").display());
    Ok(())
}

fn fly_with_log(campaign: &Campaign, run: u64, dir: &Path) -> super::run::RunResult {
    let path = dir.join(format!("run-{run:06}.csv"));
    match std::fs::File::create(&path).and_then(|f| StateCsv::new(std::io::BufWriter::new(f))) {
        Ok(mut csv) => {
            let r = campaign.fly_run(run, Some(&mut csv), false).0;
            let _ = csv.into_inner().map(|mut w| w.flush());
            r
        }
        Err(_) => {
            campaign
                .fly_run(run, None::<&mut StateCsv<std::io::Sink>>, false)
                .0
        }
    }
}

fn progress_bar(show: bool, len: u64, done: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}",
    ) {
        bar.set_style(style);
    }
    bar.set_position(done);
    bar.reset_eta();
    bar
}

/// `--rerun DIR --run I`: fly run I of the campaign in DIR again with its state CSV, a summary
/// and plots; the row must equal the campaign's.
pub fn rerun(dir: &Path, run: u64, out: Option<&Path>, no_plots: bool) -> anyhow::Result<()> {
    let manifest = Manifest::read(dir)?;
    let campaign = Campaign::build(manifest.inputs.clone())?;
    if run >= campaign.inputs.runs {
        bail!(
            "--run {run}: the campaign has runs 0..{}",
            campaign.inputs.runs - 1
        );
    }
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| dir.join(format!("rerun-{run}")));
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create", out.display()))?;
    let name = format!("run-{run}");
    let csv_path = out.join(format!("{name}.csv"));
    let file = std::fs::File::create(&csv_path)
        .with_context(|| format!("{}: cannot create", csv_path.display()))?;
    let mut csv = StateCsv::new(std::io::BufWriter::new(file))?;
    let (result, trace) = campaign.fly_run(run, Some(&mut csv), true);
    csv.into_inner()
        .and_then(|mut w| w.flush())
        .with_context(|| format!("{}: cannot write", csv_path.display()))?;
    let line = rows::row(&result);
    let header = rows::header(&campaign.columns());
    let mut text = String::new();
    for (h, v) in header.split(',').zip(line.split(',')) {
        text.push_str(&format!("{h:<40} {v}\n"));
    }
    if let Some(t) = &trace {
        text.push_str("events:\n");
        for (t, e) in &t.events {
            text.push_str(&format!("  {t:8.3} s  {e}\n"));
        }
    }
    std::fs::write(out.join("summary.txt"), &text)?;
    print!("{text}");
    println!("csv  {}", csv_path.display());
    if let (false, Some(t)) = (no_plots, &trace) {
        if !t.samples.is_empty() {
            let series = crate::scenario::command::series_of(
                &name,
                &t.samples,
                t.path_enu_m.clone(),
                t.weight_n,
                t.layer_eps_m,
            );
            for p in plot::plot_all(&series, &out)? {
                println!("plot {}", p.display());
            }
        }
    }
    let campaign_csv = dir.join("runs.csv");
    if let Ok(text) = std::fs::read_to_string(&campaign_csv) {
        let table = Table::parse(&text, &campaign_csv.display().to_string())?;
        match table.rows.get(&run) {
            Some(r) if *r == line => {
                println!("identical to run {run} of {}", campaign_csv.display())
            }
            Some(r) => bail!(
                "run {run} differs from {}:\n  campaign: {r}\n  rerun:    {line}",
                campaign_csv.display()
            ),
            None => println!("run {run} is not in {} (yet)", campaign_csv.display()),
        }
    }
    Ok(())
}

/// `--merge SHARD_DIR... --out DIR`: the shards of one campaign (same inputs, shards 1..N of the
/// same N, each complete) into one runs.csv and summary, as a local run writes them.
pub fn merge(shards: &[PathBuf], out: &Path, no_plots: bool) -> anyhow::Result<()> {
    let mut first: Option<Manifest> = None;
    let mut seen = Vec::new();
    let mut table = Table::default();
    let mut wall_s = 0.0;
    for dir in shards {
        let m = Manifest::read(dir)?;
        let Some((i, n)) = m.shard else {
            bail!("{}: not a shard (flown without --shard)", dir.display());
        };
        if let Some(f) = &first {
            if !f.inputs.same_campaign(&m.inputs) || f.shard.map(|s| s.1) != Some(n) {
                bail!(
                    "{}: a shard of another campaign than {}",
                    dir.display(),
                    shards[0].display()
                );
            }
        }
        if seen.contains(&i) {
            bail!("{}: shard {i}/{n} given twice", dir.display());
        }
        seen.push(i);
        let p = dir.join("runs.csv");
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("{}: cannot read", p.display()))?;
        let t = Table::parse(&text, &p.display().to_string())?;
        let want: Vec<u64> = (0..m.inputs.runs).filter(|r| r % n == i - 1).collect();
        let have: Vec<u64> = t.rows.keys().copied().collect();
        if have != want {
            bail!(
                "{}: shard {i}/{n} is incomplete ({} of {} runs); finish it with --resume",
                dir.display(),
                have.len(),
                want.len()
            );
        }
        if table.header.is_empty() {
            table.header = t.header.clone();
        }
        table.rows.extend(t.rows);
        let s: serde_json::Value = std::fs::read_to_string(dir.join("summary.json"))
            .ok()
            .and_then(|s| serde_json::from_str(&s).ok())
            .unwrap_or_default();
        wall_s += s["wall_s"].as_f64().unwrap_or(0.0);
        first.get_or_insert(m);
    }
    let Some(m) = first else {
        bail!("--merge needs the shard directories");
    };
    let n = m.shard.map_or(1, |s| s.1);
    if seen.len() as u64 != n {
        bail!("--merge: {} of {n} shards given", seen.len());
    }
    let campaign = Campaign::build(m.inputs.clone())?;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let manifest = Manifest { shard: None, ..m };
    manifest.write(out)?;
    write_atomic(&out.join("runs.csv"), table.text().as_bytes())?;
    finish(&campaign, &manifest, &table, out, wall_s, !no_plots, true)
}

/// Ctrl-C / SIGTERM -> `stop`: the workers finish their current run and the rows so far stay.
fn watch_ctrl_c(stop: Arc<AtomicBool>) {
    let _ = std::thread::Builder::new()
        .name("ctrl-c".into())
        .spawn(move || {
            let Ok(rt) = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
            else {
                return;
            };
            rt.block_on(async {
                #[cfg(unix)]
                {
                    use tokio::signal::unix::{signal, SignalKind};
                    if let Ok(mut term) = signal(SignalKind::terminate()) {
                        tokio::select! {
                            _ = tokio::signal::ctrl_c() => {}
                            _ = term.recv() => {}
                        }
                    } else {
                        let _ = tokio::signal::ctrl_c().await;
                    }
                }
                #[cfg(not(unix))]
                let _ = tokio::signal::ctrl_c().await;
            });
            eprintln!("stopping: finishing the runs in flight (Ctrl-C again to abort them)");
            stop.store(true, Ordering::Relaxed);
            // The handler stays installed: a second Ctrl-C ends the process (every finished row
            // is already flushed; the runs in flight are lost and --resume flies them again).
            rt.block_on(async {
                let _ = tokio::signal::ctrl_c().await;
            });
            eprintln!("aborted");
            std::process::exit(130);
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_runs_out_of_range_say_so() {
        assert_eq!(parse_runs("12"), Ok(12));
        for (bad, why) in [
            ("-5", "-5 runs"),
            ("0", "0 runs"),
            ("x", "not a whole number"),
        ] {
            let e = parse_runs(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }
}
