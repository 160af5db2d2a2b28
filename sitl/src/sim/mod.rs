//! The MAVLink vehicle (`sitl run`): firmware-core's autopilot against the plant in lock-step,
//! its MAVLink datagrams moved over UDP. One thread owns the plant and the autopilot and advances
//! both in simulated time; the sockets live on tokio tasks ([`crate::net`]) and meet the loop
//! through bounded channels; datagrams are applied at step boundaries in arrival order.
//!
//! - [`args`]: the command line and what it resolves to (endpoints, identity, directories).
//! - [`clock`]: simulated time (one fixed step, advanced in one place) and wall-clock pacing.
//! - [`vehicle`]: plant + autopilot, the deterministic core.
//! - [`runner`]: the loop: datagrams in and out, tlog, state CSV, parameter persistence.
//! - [`param_store`]: the persisted user parameters (`<data-dir>/params.toml`), checked and
//!   repaired at load; [`param_writer`]: the thread that writes them while PARAM_VALUE replies
//!   wait.
//! - [`plan_store`]: the persisted mission, geofence and rally points
//!   (`<data-dir>/mission.toml`, `fence.toml`, `rally.toml`), checked and repaired at load.
//! - [`signing_store`]: the persisted MAVLink 2 signing key and timestamps
//!   (`<data-dir>/signing.bin`).
//! - [`log_bounds`]: the bounds on a data directory's logs (runs, total size, free space).
//! - [`state_csv`]: the state CSV (also the one `sitl scenario` writes).
//! - [`log_files`]: the run's tlogs as the log-download protocol serves them.
//! - [`link_faults`]: the SIM_LINK_* datagram loss and blackouts (the plant's SIM_* environment is
//!   converted in [`crate::bridge`]).

pub mod args;
pub mod clock;
pub mod link_faults;
pub mod log_bounds;
pub mod log_files;
pub mod param_store;
pub mod param_writer;
pub mod plan_store;
pub mod runner;
pub mod signing_store;
pub mod state_csv;
pub mod vehicle;

pub use args::RunArgs;

use crate::net::{NetThread, PeerTable, UdpLink, MAX_PEERS_PER_ENDPOINT};
use crate::plant::{Plant, VehicleParams};
use crate::tlog::TlogWriter;
use anyhow::Context;
use firmware_core::autopilot::{Autopilot, BootConfig};
use param_store::ParamFile;
use runner::{Runner, StopReason};
use state_csv::StateCsv;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{SystemTime, UNIX_EPOCH};

/// Run `sitl run`.
pub fn main(args: RunArgs) -> anyhow::Result<()> {
    let cfg = args.resolve()?;
    let vehicle_params = VehicleParams::load(&args.params)?;
    let unix_time_at_boot_us = unix_now_us();

    let mut autopilot = Autopilot::new(BootConfig {
        unix_time_at_boot_us,
        ..BootConfig::new(
            cfg.system_id,
            cfg.home.lat_deg,
            cfg.home.lon_deg,
            cfg.home.alt_amsl_m,
        )
    });
    apply_boot_defaults(
        &mut autopilot,
        &vehicle_params,
        args.firmware_model,
        args.controller.as_deref(),
    )?;

    // Persisted user parameters go on top of the boot defaults; only differences are stored.
    let mut store = ParamFile::new(&cfg.data_dir, autopilot.params().clone());
    if args.wipe
        && store
            .wipe()
            .with_context(|| format!("-w: cannot delete {}", store.path().display()))?
    {
        say(format_args!("wiped {}", store.path().display()));
    }
    let loaded = store.load()?;
    for n in &loaded.notices {
        tracing::warn!("{n}");
        say(format_args!("params notice: {n}"));
    }
    for w in &loaded.warnings {
        tracing::warn!("{w}");
    }
    let mut applied = 0;
    for e in &loaded.entries {
        match autopilot.set_param(e.param, e.value) {
            Ok(()) => applied += 1,
            Err(why) => tracing::warn!(
                "{}: {} = {} refused by the firmware ({why:?}), skipped",
                store.path().display(),
                e.param,
                e.value
            ),
        }
    }
    // Loading is not a change a ground station made.
    let _ = autopilot.take_params_dirty();
    // Stored plans after the parameters (their limits validate them).
    let plan_files: Vec<plan_store::PlanFile> = plan_store::KINDS
        .iter()
        .map(|k| plan_store::PlanFile::new(&cfg.data_dir, *k))
        .collect();
    if args.wipe {
        for f in &plan_files {
            if f.wipe()
                .with_context(|| format!("-w: cannot delete {}", f.path().display()))?
            {
                say(format_args!("wiped {}", f.path().display()));
            }
        }
    }
    let restored = plan_store::restore(&cfg.data_dir, &mut autopilot)?;
    for n in &restored.notes {
        tracing::warn!("{n}");
        say(format_args!("plans notice: {n}"));
    }
    let plans_line = match restored.summary() {
        Some(line) => {
            tracing::info!("{line} from {}", cfg.data_dir.display());
            autopilot.say(
                mavlink::dialects::common::MavSeverity::MAV_SEVERITY_INFO,
                &line,
            );
            line
        }
        None => String::from("no stored plans"),
    };
    let signing = signing_store::SigningFile::new(&cfg.data_dir);
    let signing_line = signing_store::provision(
        &mut autopilot,
        &signing,
        args.wipe || args.clear_signing_key,
        args.signing_key_file.as_deref(),
    )?;

    let plant = Plant::new(
        vehicle_params.clone(),
        vehicle::floating_at_home(&vehicle_params),
    );
    let mut vehicle = vehicle::Vehicle::new(plant, autopilot)?;
    if args.pil {
        vehicle.attach_pil()?;
        say(format_args!(
            "firmware: the PIL image in QEMU netduinoplus2 (--pil)"
        ));
    }
    let dt_s = vehicle.clock().dt_us() as f64 * 1e-6;

    fs::create_dir_all(&cfg.log_dir)
        .with_context(|| format!("cannot create log directory {}", cfg.log_dir.display()))?;
    let (tlog_path, tlog_file, csv_path, csv_file) =
        create_logs(&cfg.log_dir, unix_time_at_boot_us)?;
    let sea = vehicle.plant().wave_components();
    if !sea.is_empty() {
        // The run's sea beside its logs: STAMP.waves.csv (issue 17).
        let path = csv_path.with_extension("waves.csv");
        crate::plant::surface::write_table(&path, sea)
            .with_context(|| format!("cannot write {}", path.display()))?;
        say(format_args!("waves {}", path.display()));
    }
    let log_bounds = log_bounds::LogBounds {
        max_runs: args.log_max_runs as usize,
        max_bytes: args.log_max_mb.saturating_mul(1_000_000),
        min_free_bytes: args.log_min_free_mb.saturating_mul(1_000_000),
    };
    let current_run = tlog_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match log_bounds::prune(&cfg.log_dir, &log_bounds, &current_run) {
        Ok(p) if !p.removed.is_empty() => say(format_args!(
            "logs: removed the {} oldest run(s) ({} MB) of {}; {} runs kept (--log-max-runs {}, --log-max-mb {})",
            p.removed.len(),
            p.freed_bytes / 1_000_000,
            cfg.log_dir.display(),
            p.runs_left,
            args.log_max_runs,
            args.log_max_mb
        )),
        Ok(_) => {}
        Err(e) => tracing::warn!("logs: cannot check {}: {e}", cfg.log_dir.display()),
    }

    let net = NetThread::start().context("cannot start the network thread")?;
    let link = UdpLink::bind(net.handle(), &cfg.endpoints)?;
    let stop = Arc::new(AtomicBool::new(false));
    spawn_signal_watch(net.handle(), stop.clone());

    say(format_args!(
        "vehicle sysid {} compid 1, home {:.7},{:.7} surface {} m AMSL, speedup {}",
        cfg.system_id, cfg.home.lat_deg, cfg.home.lon_deg, cfg.home.alt_amsl_m, cfg.speedup
    ));
    for (ep, local) in cfg.endpoints.iter().zip(link.local_addrs()) {
        say(format_args!(
            "endpoint {} bound {} sends to {}",
            ep.name, local, ep.default_remote
        ));
    }
    let loaded_from = match loaded.source {
        param_store::Source::Fresh => "none yet",
        param_store::Source::Store => "loaded",
        param_store::Source::Backup => "loaded from the last good copy",
    };
    say(format_args!(
        "params {} ({loaded_from}; {applied} persisted values applied)",
        store.path().display()
    ));
    say(format_args!(
        "firmware vehicle model: {}",
        match args.firmware_model {
            crate::bridge::FirmwareModel::Plant => "the plant's (--firmware-model plant)",
            crate::bridge::FirmwareModel::Nominal =>
                "the bundled vehicle (--firmware-model nominal)",
        }
    ));
    say(format_args!("{signing_line}"));
    say(format_args!(
        "plans {}: {plans_line}",
        cfg.data_dir.display()
    ));
    say(format_args!("tlog {}", tlog_path.display()));
    say(format_args!("csv {}", csv_path.display()));
    let view = match args.view {
        Some(addr) => {
            let name = format!("sysid {} ({})", cfg.system_id, csv_path.display());
            let (server, publisher) = crate::view::start_live(addr, &name)?;
            say(format_args!("view http://{}/", server.local_addr()));
            Some((server, publisher))
        }
        None => None,
    };
    say(format_args!("ready"));

    let csv_every_steps = (1.0 / (cfg.csv_rate_hz * dt_s)).round().max(1.0) as u64;
    let peers = PeerTable::new(&cfg.endpoints, MAX_PEERS_PER_ENDPOINT);
    let mut runner = Runner::new(
        vehicle,
        link,
        peers,
        TlogWriter::new(tlog_file),
        StateCsv::new(csv_file)?,
        Some(store),
        unix_time_at_boot_us,
        csv_every_steps,
    );
    runner.set_signing_store(signing);
    runner.set_plan_stores(plan_files);
    // PX4 SITL starts both MAVLink instances with -f.
    runner.set_forwarding(true);
    runner.set_log_files(log_files::LogFiles::new(&cfg.log_dir));
    let view_server = view.map(|(server, publisher)| {
        runner.set_view(publisher);
        server
    });
    runner.set_log_bounds(
        cfg.log_dir.clone(),
        current_run,
        log_bounds,
        args.log_disarmed,
    );
    let mut pacer = clock::WallPacer::new(cfg.speedup);
    let reason = runner.run(&mut pacer, &stop, cfg.duration_us);
    runner.finish_params();
    runner.flush();
    runner.save_signing();

    let t_s = runner.vehicle().clock().now_s();
    let s = runner.stats();
    let fw = runner.vehicle().autopilot().link_stats();
    let net_stats = runner.link().stats();
    let why = match reason {
        StopReason::Duration => "duration reached",
        StopReason::Signal => "signal",
        StopReason::PilFailed => "the PIL image failed",
    };
    say(format_args!("stopped ({why}) at t = {t_s:.3} s simulated"));
    if let Some((at_s, why)) = &runner.log_loss().stopped {
        say(format_args!(
            "logs: stopped at t = {at_s:.1} s ({why}): {} tlog frames and {} CSV rows not written",
            runner.log_loss().frames,
            runner.log_loss().rows
        ));
    }
    say(format_args!(
        "link in: {} datagrams, {} frames, {} malformed, {} without a peer slot; firmware: {} frames accepted, {} dropped",
        s.datagrams_in, s.frames_in, s.datagrams_malformed, s.datagrams_no_peer_slot,
        fw.frames_received, fw.frames_dropped
    ));
    let sg = fw.signing;
    if runner.vehicle().autopilot().signing_on() || sg.dropped() + sg.allowed_unsigned > 0 {
        say(format_args!(
            "signing: dropped {} unsigned, {} bad signature, {} replayed, {} stale; {} allow-listed unsigned accepted; {} saves, {} failed",
            sg.unsigned, sg.bad_signature, sg.replay, sg.stale, sg.allowed_unsigned,
            s.signing_saves, s.signing_save_errors
        ));
    }
    if s.sim_lost_in + s.sim_lost_out + s.environment_changes > 0 {
        say(format_args!(
            "simulated faults: {} inbound and {} outbound datagrams lost (SIM_LINK_*), {} environment changes",
            s.sim_lost_in, s.sim_lost_out, s.environment_changes
        ));
    }
    say(format_args!(
        "link out: {} frames, {} datagrams queued for {} peers, {} sent; sockets dropped {} oversize, {} inbound queue full, {} outbound queue full, {} send errors",
        s.frames_out,
        s.datagrams_out,
        runner.peers().len(),
        net_stats.tx_datagrams,
        net_stats.rx_oversize,
        net_stats.rx_queue_full,
        net_stats.tx_queue_full,
        net_stats.tx_errors
    ));
    say(format_args!("drops: {}", runner.drops()));
    if let Some(v) = &view_server {
        say(format_args!("view: {}", v.summary()));
    }
    let pil = runner.vehicle_mut().finish_pil();
    if let Some(Ok(budget)) = &pil {
        print!("{}", budget.text());
    }
    if let Some((sim_s, wall_s)) = runner.real_time() {
        say(format_args!(
            "real time: {sim_s:.3} s simulated in {wall_s:.3} s wall ({:.4} simulated s per wall s, --speedup {}); peak memory {}",
            sim_s / wall_s.max(1e-9),
            cfg.speedup,
            peak_rss().map_or_else(|| String::from("not measured"), |kb| format!("{:.1} MB", kb as f64 / 1024.0))
        ));
    }
    if pacer.resyncs() > 0 {
        say(format_args!(
            "could not keep up with --speedup {} ({} schedule restarts)",
            cfg.speedup,
            pacer.resyncs()
        ));
    }
    let s = runner.stats();
    say(format_args!(
        "parameters: {} saves, {} failed; {} PARAM_VALUE datagrams waited for a save (longest {:.1} ms), {} dropped unsaved",
        s.param_saves,
        s.param_save_errors,
        s.param_acks_held,
        runner.longest_param_ack_wait().as_secs_f64() * 1e3,
        s.param_acks_dropped
    ));
    say(format_args!(
        "wrote {} ({} frames), {} ({} rows); {} parameter saves, {} failed",
        tlog_path.display(),
        runner.tlog_frames(),
        csv_path.display(),
        runner.csv_rows(),
        s.param_saves,
        s.param_save_errors
    ));
    let (tlog, csv) = runner.finish().context("cannot finish the run's logs")?;
    tlog.sync_all().ok();
    csv.sync_all().ok();
    drop(net);
    if s.log_errors > 0 {
        anyhow::bail!("{} log writes failed (see the warning above)", s.log_errors);
    }
    if let Some(Err(e)) = pil {
        return Err(e);
    }
    Ok(())
}

/// Where the firmware's controller defaults are when `--controller` is not given.
pub const DEFAULT_CONTROLLER_FILE: &str = "params/controller.toml";

/// Firmware defaults before any persisted value: the controller's defaults (`--controller`, or
/// `params/controller.toml` if it exists, else the firmware table's own defaults, which that file
/// lists), then the vehicle-model parameters `model` gives for the plant
/// ([`crate::bridge::firmware_vehicle_values`]: the plant's own, so the controller's model and the
/// plant agree, or the bundled vehicle's), then the SIM_* parameters from the vehicle file's
/// `[environment]`. A value the firmware refuses stops the start: the files are wrong.
fn apply_boot_defaults(
    autopilot: &mut Autopilot,
    vehicle: &VehicleParams,
    model: crate::bridge::FirmwareModel,
    controller: Option<&Path>,
) -> anyhow::Result<()> {
    let default = Path::new(DEFAULT_CONTROLLER_FILE);
    let file = match controller {
        Some(p) => Some(p),
        None if default.exists() => Some(default),
        None => {
            tracing::info!(
                "{DEFAULT_CONTROLLER_FILE} not found here; using the firmware's built-in defaults"
            );
            None
        }
    };
    if let Some(path) = file {
        for (param, value) in crate::bridge::load_controller_toml(path)? {
            autopilot.set_param(param, value).map_err(|e| {
                anyhow::anyhow!("{}: {param} = {value} refused: {e:?}", path.display())
            })?;
        }
    }
    for (param, value) in crate::bridge::firmware_vehicle_values(vehicle, model) {
        autopilot
            .set_param(param, value)
            .map_err(|error| crate::bridge::ModelParamError {
                param,
                value,
                error,
            })?;
    }
    // The world the plant starts in, so SIM_* read back what the plant does.
    for (param, value) in crate::bridge::sim_params(&vehicle.environment) {
        autopilot.set_param(param, value).map_err(|e| {
            anyhow::anyhow!(
                "vehicle [environment] gives {param} = {value}, which the firmware refuses ({e:?})"
            )
        })?;
    }
    Ok(())
}

/// One status line on stdout, `sitl: ...`; the harness reads these. A closed stdout is ignored.
fn say(args: std::fmt::Arguments<'_>) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "sitl: {args}");
    let _ = out.flush();
}

/// Peak resident memory of this process [kB] (Linux `VmHWM`).
fn peak_rss() -> Option<u64> {
    let status = fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn unix_now_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as u64)
        .unwrap_or(0)
}

/// `<dir>/<stamp>.tlog` and `<dir>/<stamp>.csv`, stamp = UTC boot time `YYYYmmdd-HHMMSS`, with
/// `-2`, `-3`... if a run in the same second already took it. Both are created new, never
/// overwritten.
fn create_logs(dir: &Path, unix_us: u64) -> anyhow::Result<(PathBuf, File, PathBuf, File)> {
    let stamp = utc_stamp(unix_us / 1_000_000);
    for n in 1..1000 {
        let stem = if n == 1 {
            stamp.clone()
        } else {
            format!("{stamp}-{n}")
        };
        let tlog_path = dir.join(format!("{stem}.tlog"));
        let csv_path = dir.join(format!("{stem}.csv"));
        let new = |p: &Path| OpenOptions::new().write(true).create_new(true).open(p);
        let tlog = match new(&tlog_path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(e).with_context(|| format!("cannot create {}", tlog_path.display()))
            }
        };
        match new(&csv_path) {
            Ok(csv) => return Ok((tlog_path, tlog, csv_path, csv)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                drop(tlog);
                let _ = fs::remove_file(&tlog_path);
            }
            Err(e) => {
                return Err(e).with_context(|| format!("cannot create {}", csv_path.display()))
            }
        }
    }
    anyhow::bail!("no free log name for {stamp} in {}", dir.display())
}

/// `YYYYmmdd-HHMMSS` of a unix time, UTC (civil-from-days, proleptic Gregorian).
fn utc_stamp(unix_s: u64) -> String {
    let days = (unix_s / 86_400) as i64;
    let secs = unix_s % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

/// Ctrl-C or SIGTERM (how test harnesses stop a process) -> `stop`, checked by the loop at every
/// step, which then flushes its logs and exits cleanly.
fn spawn_signal_watch(rt: &tokio::runtime::Handle, stop: Arc<AtomicBool>) {
    rt.spawn(async move {
        #[cfg(unix)]
        {
            use tokio::signal::unix::{signal, SignalKind};
            let mut term = match signal(SignalKind::terminate()) {
                Ok(s) => s,
                Err(_) => {
                    let _ = tokio::signal::ctrl_c().await;
                    stop.store(true, Ordering::Relaxed);
                    return;
                }
            };
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
        }
        #[cfg(not(unix))]
        let _ = tokio::signal::ctrl_c().await;
        stop.store(true, Ordering::Relaxed);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_utc_stamp() {
        assert_eq!(utc_stamp(0), "19700101-000000");
        // 2024-02-29 12:34:56 UTC
        assert_eq!(utc_stamp(1_709_210_096), "20240229-123456");
        assert_eq!(utc_stamp(1_765_520_000), "20251212-061320");
    }

    #[test]
    fn test_log_names_never_collide() {
        let dir = tempfile::tempdir().unwrap();
        let (a, _, ac, _) = create_logs(dir.path(), 1_709_210_096_000_000).unwrap();
        let (b, _, bc, _) = create_logs(dir.path(), 1_709_210_096_500_000).unwrap();
        assert_eq!(a.file_name().unwrap(), "20240229-123456.tlog");
        assert_eq!(ac.file_name().unwrap(), "20240229-123456.csv");
        assert_eq!(b.file_name().unwrap(), "20240229-123456-2.tlog");
        assert_eq!(bc.file_name().unwrap(), "20240229-123456-2.csv");
    }
}
