//! The lock-step loop: moves datagrams between a [`Link`] and the [`Vehicle`] at step boundaries,
//! logs both directions to the tlog and the state to the CSV, persists parameters (through the
//! writer thread, holding PARAM_VALUE replies until the store is on disk), hands the firmware
//! the [`LinkClock`]'s time, and lets a [`Pacer`] decide only how long to sleep. Generic over
//! the link and the sinks so a test can run it in-process with scripted datagrams and a
//! scripted link clock.

use super::clock::{LinkClock, Pacer, WallLinkClock};
use super::link_faults::LinkFaults;
use super::log_bounds::{self, LogBounds};
use super::param_store::ParamFile;
use super::param_writer::{AckGate, ParamWriter, Progress};
use super::plan_store::PlanFile;
use super::signing_store::SigningFile;
use super::state_csv::{FirmwareView, StateCsv};
use super::vehicle::Vehicle;
use crate::bridge;
use crate::net::{Link, NetStats, PeerTable};
use crate::tlog::{self, TlogWriter};
use firmware_core::link::outbox::PRIMARY_LINK_ID;
use firmware_core::mission::service::plan_bit;
use firmware_core::mission::PlanKind;
use firmware_core::params::sim::SimSettings;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Datagrams handed to the firmware per step boundary at most; the rest wait (in order) for the
/// next boundary, so a flood cannot stall simulated time.
pub const MAX_DATAGRAMS_PER_STEP: usize = 256;
/// Outgoing frames taken from the firmware per step at most (a guard, not a rate).
pub const MAX_FRAMES_PER_STEP: usize = 1024;
/// Room for one outgoing MAVLink frame (280 bytes at most, signed MAVLink 2).
const FRAME_BUF_BYTES: usize = 300;
/// Logs are flushed this often (wall clock), so a killed process loses little.
const FLUSH_EVERY: Duration = Duration::from_secs(1);
/// Drops are logged at most this often (wall clock), when there were new ones.
const DROP_REPORT_EVERY: Duration = Duration::from_secs(5);

/// Counters of the host loop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoopStats {
    /// Datagrams handed to the firmware.
    pub datagrams_in: u64,
    /// Of those, datagrams with bytes outside any CRC-valid frame (garbage, truncated, bad CRC).
    pub datagrams_malformed: u64,
    /// CRC-valid frames received (and logged).
    pub frames_in: u64,
    /// Datagrams dropped because the sender's endpoint had no free peer slot.
    pub datagrams_no_peer_slot: u64,
    /// Steps that took [`MAX_DATAGRAMS_PER_STEP`] datagrams (the rest waited for the next step,
    /// none lost here).
    pub intake_limit_steps: u64,
    /// Inbound datagrams lost on purpose (SIM_LINK_LOSS, SIM_LINK_OUT).
    pub sim_lost_in: u64,
    /// Outbound datagrams lost on purpose (SIM_LINK_LOSS, SIM_LINK_OUT).
    pub sim_lost_out: u64,
    /// Times the SIM_* settings changed the plant's environment.
    pub environment_changes: u64,
    /// Frames the firmware sent (each goes to every peer).
    pub frames_out: u64,
    /// Datagrams queued to the link (frames x peers).
    pub datagrams_out: u64,
    /// Received frames sent on to the peers of the other endpoints (PX4's `-f`).
    pub frames_forwarded: u64,
    /// Successful writes of the parameter store.
    pub param_saves: u64,
    /// Failed writes of the parameter store (warned; retried on the next change).
    pub param_save_errors: u64,
    /// Plan stores written (mission, fence, rally uploads and clears).
    pub plan_saves: u64,
    /// Plan store writes that failed.
    pub plan_save_errors: u64,
    /// MISSION_ACKs dropped because their plan could not be stored.
    pub plan_acks_dropped: u64,
    /// Successful writes of the signing state.
    pub signing_saves: u64,
    /// Failed writes of the signing state (warned; retried when next due).
    pub signing_save_errors: u64,
    /// PARAM_VALUE datagrams that waited for the store to be on disk before going out.
    pub param_acks_held: u64,
    /// PARAM_VALUE datagrams dropped because their store write failed (or too many waited).
    pub param_acks_dropped: u64,
    /// Log write errors (the first one is warned).
    pub log_errors: u64,
}

/// Why the loop stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// `--duration` reached.
    Duration,
    /// Ctrl-C / SIGTERM.
    Signal,
    /// `--pil`: the image failed or differed from the host build (crate::pil).
    PilFailed,
}

/// The loop and everything it writes.
pub struct Runner<L: Link, W: Write> {
    vehicle: Vehicle,
    link: L,
    peers: PeerTable,
    tlog: TlogWriter<W>,
    csv: StateCsv<W>,
    params: Option<ParamFile>,
    signing: Option<SigningFile>,
    /// The plan stores (mission, fence, rally), written in the loop before the step's frames.
    plans: Vec<PlanFile>,
    /// A plan store write failed this step: its MISSION_ACK is dropped (not acknowledged).
    plan_save_failed: bool,
    /// The log directory's bounds (None: unbounded, the in-process tests' sinks).
    log_guard: Option<LogGuard>,
    /// What the logs lost once they stopped.
    log_loss: LogLoss,
    /// Write CSV rows while disarmed (ArduPilot's LOG_DISARMED).
    log_disarmed: bool,
    writer: Option<ParamWriter>,
    acks: AckGate,
    unix_time_at_boot_us: u64,
    csv_every_steps: u64,
    last_actuators: Option<firmware_core::feedback::Actuators>,
    stats: LoopStats,
    frame: [u8; FRAME_BUF_BYTES],
    link_clock: Box<dyn LinkClock>,
    sim: SimSettings,
    link_faults: LinkFaults,
    /// Wall clock and simulated time when `run` started.
    started: Option<(Instant, u64)>,
    /// Wall clock and simulated time when `run` returned.
    stopped: Option<(Instant, u64)>,
    /// Forward peers' frames between the endpoints ([`Runner::set_forwarding`]).
    forwarding: bool,
    /// The logs the log-download protocol serves ([`Runner::set_log_files`]).
    log_files: Option<super::log_files::LogFiles>,
    /// The live view's side of the loop (`--view`), reading only.
    view: Option<crate::view::Publisher>,
}

impl<L: Link, W: Write> Runner<L, W> {
    /// A loop over `vehicle` and `link`. Frames are stamped `unix_time_at_boot_us` + simulated
    /// time in `tlog`; a CSV row is written every `csv_every_steps` steps; `params`, if given, is
    /// rewritten whenever the firmware reports a changed parameter (by a writer thread; without
    /// one, in the loop), and the PARAM_VALUE replies wait until it is on disk.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        vehicle: Vehicle,
        link: L,
        peers: PeerTable,
        tlog: TlogWriter<W>,
        csv: StateCsv<W>,
        params: Option<ParamFile>,
        unix_time_at_boot_us: u64,
        csv_every_steps: u64,
    ) -> Self {
        // The plant starts in the world the SIM_* parameters describe at boot (sitl run sets
        // them from the vehicle file's [environment]); only changes are applied later.
        let sim = vehicle.autopilot().sim_settings();
        let writer = params
            .as_ref()
            .and_then(|f| match ParamWriter::start(f.clone()) {
                Ok(w) => Some(w),
                Err(e) => {
                    tracing::warn!("no parameter writer thread ({e}): saving in the loop");
                    None
                }
            });
        Self {
            sim,
            writer,
            acks: AckGate::default(),
            link_faults: LinkFaults::default(),
            vehicle,
            link,
            peers,
            tlog,
            csv,
            params,
            signing: None,
            plans: Vec::new(),
            plan_save_failed: false,
            log_guard: None,
            log_loss: LogLoss::default(),
            log_disarmed: true,
            unix_time_at_boot_us,
            csv_every_steps: csv_every_steps.max(1),
            last_actuators: None,
            stats: LoopStats::default(),
            frame: [0; FRAME_BUF_BYTES],
            started: None,
            stopped: None,
            view: None,
            link_clock: Box::new(WallLinkClock::new()),
            forwarding: false,
            log_files: None,
        }
    }

    /// Time the firmware's link protocols by `clock` instead of the wall clock (tests).
    pub fn with_link_clock(mut self, clock: Box<dyn LinkClock>) -> Self {
        self.link_clock = clock;
        self
    }

    /// The vehicle.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The vehicle, e.g. to end a `--pil` run.
    pub fn vehicle_mut(&mut self) -> &mut Vehicle {
        &mut self.vehicle
    }

    /// The link.
    pub fn link(&self) -> &L {
        &self.link
    }

    /// The peer table.
    pub fn peers(&self) -> &PeerTable {
        &self.peers
    }

    /// Loop counters.
    pub fn stats(&self) -> LoopStats {
        self.stats
    }

    /// The last commands the firmware gave.
    pub fn last_actuators(&self) -> Option<firmware_core::feedback::Actuators> {
        self.last_actuators
    }

    /// Keep the log directory within `bounds` while running (`current`: this run's stem, never
    /// removed); `log_disarmed` false writes CSV rows only while armed.
    pub fn set_log_bounds(
        &mut self,
        dir: PathBuf,
        current: String,
        bounds: LogBounds,
        log_disarmed: bool,
    ) {
        self.log_guard = Some(LogGuard {
            dir,
            current,
            bounds,
            checked: None,
        });
        self.log_disarmed = log_disarmed;
    }

    /// What the logs lost once they stopped: (simulated time and why), frames, rows.
    pub fn log_loss(&self) -> &LogLoss {
        &self.log_loss
    }

    /// The log bounds, checked every [`LOG_CHECK_EVERY_STEPS`]: the oldest runs removed beyond
    /// them; this run's logs stopped when the free space falls below the reserve or the run
    /// alone exceeds the size bound (STATUSTEXT WARNING and a warning line, once).
    fn check_logs(&mut self) {
        if self.log_loss.stopped.is_some() {
            return;
        }
        let Some(g) = &mut self.log_guard else {
            return;
        };
        if g.checked.is_some_and(|t| t.elapsed() < LOG_CHECK_MIN_WALL) {
            return;
        }
        g.checked = Some(Instant::now());
        let Some(g) = &self.log_guard else { return };
        let flushed = self.tlog.flush().and_then(|()| self.csv.flush());
        let mut why = None;
        match log_bounds::prune(&g.dir, &g.bounds, &g.current) {
            Ok(p) => {
                if !p.removed.is_empty() {
                    tracing::info!(
                        "logs: removed the {} oldest run(s) of {} ({} MB) to stay within {} runs, {} MB",
                        p.removed.len(),
                        g.dir.display(),
                        p.freed_bytes / 1_000_000,
                        g.bounds.max_runs,
                        g.bounds.max_bytes / 1_000_000
                    );
                }
                // At 90 %: the writes until the next check must still fit under the bound.
                if p.current_bytes >= g.bounds.max_bytes / 10 * 9 {
                    why = Some(format!(
                        "this run's logs reached --log-max-mb {}",
                        g.bounds.max_bytes / 1_000_000
                    ));
                }
            }
            Err(e) => tracing::warn!("logs: cannot check {}: {e}", g.dir.display()),
        }
        match log_bounds::free_bytes(&g.dir) {
            Ok(free) if free < g.bounds.min_free_bytes => {
                why = Some(format!(
                    "disk free {} MB below --log-min-free-mb {}",
                    free / 1_000_000,
                    g.bounds.min_free_bytes / 1_000_000
                ))
            }
            Ok(_) => {}
            Err(e) => tracing::warn!(
                "logs: cannot read the free space of {}: {e}",
                g.dir.display()
            ),
        }
        if flushed.is_err() && why.is_none() {
            why = Some(String::from("the log files cannot be written"));
        }
        if let Some(why) = why {
            let t_s = self.vehicle.clock().now_s();
            tracing::warn!(
                "logs stopped at t = {t_s:.1} s simulated: {why}; the run goes on (parameter, \
                 plan and key saves are kept room for)"
            );
            self.vehicle.autopilot_mut().say(
                mavlink::dialects::common::MavSeverity::MAV_SEVERITY_WARNING,
                "Logs stopped: disk almost full",
            );
            self.log_loss.stopped = Some((t_s, why));
        }
    }

    /// Persist the plans (mission, fence, rally) to these stores whenever a ground station
    /// replaces or clears one; its MISSION_ACK goes out only once the store is on disk.
    pub fn set_plan_stores(&mut self, stores: Vec<PlanFile>) {
        self.plans = stores;
    }

    /// Hand snapshots to the live view (`--view`); it only reads.
    pub fn set_view(&mut self, view: crate::view::Publisher) {
        self.view = Some(view);
    }

    /// Persist the signing state to `store` whenever the firmware says it is due (and on
    /// [`Self::save_signing`]).
    pub fn set_signing_store(&mut self, store: SigningFile) {
        self.signing = Some(store);
    }

    /// Run until `stop` is set or simulated time reaches `until_us`, pacing with `pacer`.
    pub fn run(
        &mut self,
        pacer: &mut dyn Pacer,
        stop: &AtomicBool,
        until_us: Option<u64>,
    ) -> StopReason {
        let mut last_flush = Instant::now();
        let mut last_report = (Instant::now(), self.drops());
        self.started = Some((Instant::now(), self.vehicle.now_us()));
        loop {
            let reason = if stop.load(Ordering::Relaxed) {
                Some(StopReason::Signal)
            } else if until_us.is_some_and(|t| self.vehicle.now_us() >= t) {
                Some(StopReason::Duration)
            } else if self.vehicle.pil_failed().is_some() {
                Some(StopReason::PilFailed)
            } else {
                None
            };
            if let Some(r) = reason {
                self.stopped = Some((Instant::now(), self.vehicle.now_us()));
                return r;
            }
            pacer.wait_until(self.vehicle.now_us());
            self.step();
            if last_flush.elapsed() >= FLUSH_EVERY {
                self.flush();
                last_flush = Instant::now();
            }
            if last_report.0.elapsed() >= DROP_REPORT_EVERY {
                let now = self.drops();
                if now.total() > last_report.1.total() {
                    tracing::warn!(
                        "datagrams dropped in the last {:.0} s: {}",
                        last_report.0.elapsed().as_secs_f64(),
                        now.since(&last_report.1)
                    );
                }
                last_report = (Instant::now(), now);
            }
        }
    }

    /// One step boundary and one step: the link clock's time to the firmware, inbound
    /// datagrams, control, outbound frames, parameter persistence, the CSV row, then the plant
    /// step that advances time.
    pub fn step(&mut self) {
        let now_us = self.vehicle.now_us();
        let stamp_us = self.unix_time_at_boot_us + now_us;
        let link_us = self.link_clock.now_us(now_us);
        self.vehicle.set_link_time(link_us);

        let mut taken = 0;
        for _ in 0..MAX_DATAGRAMS_PER_STEP {
            let Some(d) = self.link.recv(now_us) else {
                break;
            };
            taken += 1;
            if self.link_faults.drop_inbound(&self.sim) {
                self.stats.sim_lost_in += 1;
                continue;
            }
            let Some(peer) = self.peers.note_sender(d.endpoint, d.addr, now_us) else {
                self.stats.datagrams_no_peer_slot += 1;
                continue;
            };
            let frames = tlog::valid_frames(&d.bytes);
            let framed: usize = frames.iter().map(Vec::len).sum();
            if framed != d.bytes.len() {
                self.stats.datagrams_malformed += 1;
            }
            for f in &frames {
                let r = if self.log_loss.stopped.is_some() {
                    self.log_loss.frames += 1;
                    Ok(())
                } else {
                    self.tlog.write_frame(stamp_us, f)
                };
                self.note_log(r);
            }
            self.stats.frames_in += frames.len() as u64;
            self.stats.datagrams_in += 1;
            self.vehicle.receive(peer, &d.bytes);
            if self.forwarding {
                self.forward(d.endpoint, &frames);
            }
        }
        if taken == MAX_DATAGRAMS_PER_STEP {
            self.stats.intake_limit_steps += 1;
        }

        let actuators = self.vehicle.control();
        self.last_actuators = Some(actuators);
        self.serve_logs();

        // Acknowledged means on disk: a changed store is handed to the writer before this
        // step's frames are polled, and its PARAM_VALUE replies wait until it is written.
        if self.vehicle.autopilot_mut().take_params_dirty() {
            self.persist_params();
        }
        let plans = self.vehicle.autopilot_mut().take_plans_dirty();
        self.plan_save_failed = plans != 0 && !self.persist_plans(plans);
        let progress = self.param_progress();
        self.release_acks(&progress);
        for _ in 0..MAX_FRAMES_PER_STEP {
            let Some(n) = self.vehicle.poll_transmit(&mut self.frame) else {
                break;
            };
            let n = n.min(FRAME_BUF_BYTES);
            let r = if self.log_loss.stopped.is_some() {
                self.log_loss.frames += 1;
                Ok(())
            } else {
                self.tlog.write_frame(stamp_us, &self.frame[..n])
            };
            self.stats.frames_out += 1;
            if let Some(v) = &mut self.view {
                v.frame_out(&self.frame[..n], now_us as f64 * 1e-6);
            }
            // Signing: each endpoint is a link, its index the link id; the frame comes signed
            // for link 0 and is signed again for each other endpoint (peers come in endpoint
            // order). Unsigned frames are left as they are.
            let mut link = PRIMARY_LINK_ID as usize;
            let hold = self.writer.is_some()
                && is_param_value(&self.frame[..n])
                && self.acks.must_hold(&progress);
            if self.plan_save_failed && is_mission_ack(&self.frame[..n]) {
                // Not stored, so not acknowledged: the ground station's upload times out.
                self.stats.plan_acks_dropped += 1;
                self.note_log(r);
                continue;
            }
            for (_, p) in self.peers.peers() {
                if p.endpoint != link {
                    link = p.endpoint;
                    let id = u8::try_from(link).unwrap_or(u8::MAX);
                    self.vehicle
                        .autopilot_mut()
                        .sign_for_link(&mut self.frame[..n], id);
                }
                if self.link_faults.drop_outbound(&self.sim) {
                    self.stats.sim_lost_out += 1;
                    continue;
                }
                if hold {
                    self.acks.hold(p.endpoint, p.addr, &self.frame[..n]);
                } else {
                    self.link.send(p.endpoint, p.addr, &self.frame[..n]);
                    self.stats.datagrams_out += 1;
                }
            }
            self.note_log(r);
        }
        self.stats.param_acks_held = self.acks.held_total;
        self.stats.param_acks_dropped = self.acks.dropped;
        if self.vehicle.autopilot_mut().take_signing_due() {
            self.save_signing();
        }

        // Every step: a blackout starts and ends with the step that times it, and a changed
        // SIM_* value reaches the plant before its next step.
        self.refresh_world();

        let steps = self.vehicle.clock().steps();
        if steps.is_multiple_of(LOG_CHECK_EVERY_STEPS) {
            self.check_logs();
        }
        let armed = self.vehicle.autopilot().is_armed();
        if steps.is_multiple_of(self.csv_every_steps) && self.log_loss.stopped.is_some() {
            self.log_loss.rows += 1;
        } else if steps.is_multiple_of(self.csv_every_steps) && (armed || self.log_disarmed) {
            let plant = self.vehicle.plant();
            let r = self.csv.write_row(
                plant.state(),
                &actuators,
                plant.medium_columns(),
                &firmware_view(&self.vehicle),
                None,
            );
            self.note_log(r);
        }
        if let Some(v) = &mut self.view {
            v.step(&self.vehicle, &actuators, &self.peers);
        }

        self.vehicle.advance(&actuators);
    }

    /// Forward what peers say to the other endpoints, as PX4 SITL (`-f`) does: on for `sitl
    /// run`, off unless set.
    pub fn set_forwarding(&mut self, on: bool) {
        self.forwarding = on;
    }

    /// Serve `files` to the log-download protocol (none: every list is empty).
    pub fn set_log_files(&mut self, files: super::log_files::LogFiles) {
        self.log_files = Some(files);
    }

    /// Read what the log-download protocol asks for and hand it in (the tlog flushed first, so
    /// a listed size is on disk).
    fn serve_logs(&mut self) {
        use firmware_core::link::log_protocol::LogWant;
        let Some(want) = self.vehicle.autopilot().log_want() else {
            return;
        };
        match want {
            LogWant::List => {
                let r = self.tlog.flush();
                self.note_log(r);
                let list = self
                    .log_files
                    .as_mut()
                    .map(|f| f.list())
                    .unwrap_or_default();
                self.vehicle.autopilot_mut().log_list(&list);
            }
            LogWant::Data { id, ofs, len } => {
                let bytes = self.log_files.as_ref().and_then(|f| f.read(id, ofs, len));
                self.vehicle
                    .autopilot_mut()
                    .log_data(id, ofs, bytes.as_deref());
            }
        }
    }

    /// Send the frames a peer of `from_endpoint` sent ([`crate::net::forwards`]) to every peer
    /// of the other endpoints.
    fn forward(&mut self, from_endpoint: usize, frames: &[Vec<u8>]) {
        let own = self.vehicle.autopilot().boot_config().system_id;
        for f in frames.iter().filter(|f| crate::net::forwards(f, own)) {
            for (_, p) in self.peers.peers() {
                if p.endpoint != from_endpoint {
                    self.link.send(p.endpoint, p.addr, f);
                }
            }
            self.stats.frames_forwarded += 1;
        }
    }

    /// Flush the tlog and the CSV.
    pub fn flush(&mut self) {
        let r = self.tlog.flush().and_then(|()| self.csv.flush());
        self.note_log(r);
    }

    /// Flush and hand back the sinks (tlog, csv).
    pub fn finish(self) -> std::io::Result<(W, W)> {
        Ok((self.tlog.into_inner()?, self.csv.into_inner()?))
    }

    /// Frames in the tlog so far.
    pub fn tlog_frames(&self) -> u64 {
        self.tlog.frames_written()
    }

    /// Rows in the CSV so far.
    pub fn csv_rows(&self) -> u64 {
        self.csv.rows()
    }

    /// Re-read the SIM_* settings; apply a changed environment to the plant before its next step.
    fn refresh_world(&mut self) {
        let now = self.vehicle.autopilot().sim_settings();
        if !bridge::same_environment(&now, &self.sim) {
            let env = bridge::environment(&now);
            if let Err((key, value, rule)) = env.check() {
                // The firmware's ranges should prevent this; the plant sanitizes anyway.
                tracing::warn!("SIM_* environment {key} = {value} {rule}; using its healthy value");
            }
            tracing::info!(
                "t = {:.3} s: environment changed by SIM_* parameters",
                self.vehicle.clock().now_s()
            );
            self.vehicle.plant_mut().set_environment(env);
            self.stats.environment_changes += 1;
        }
        self.vehicle.set_gps_fix(!now.gps_off);
        self.sim = now;
    }

    /// Wait for the parameter writer and send the replies it held (at exit).
    pub fn finish_params(&mut self) {
        if let Some(w) = &self.writer {
            let p = w.flush();
            self.stats.param_saves = p.saves;
            self.stats.param_save_errors = p.errors;
            self.release_acks(&p);
        }
        self.stats.param_acks_held = self.acks.held_total;
        self.stats.param_acks_dropped = self.acks.dropped;
    }

    /// The longest a PARAM_VALUE reply waited for the store so far (wall clock).
    pub fn longest_param_ack_wait(&self) -> Duration {
        self.acks.longest_wait
    }

    /// Simulated and wall-clock seconds of the last `run` (so far, while it runs).
    pub fn real_time(&self) -> Option<(f64, f64)> {
        let (wall0, sim0) = self.started?;
        let (wall1, sim1) = self
            .stopped
            .unwrap_or((Instant::now(), self.vehicle.now_us()));
        Some((
            (sim1 - sim0) as f64 * 1e-6,
            wall1.duration_since(wall0).as_secs_f64(),
        ))
    }

    /// Every place a datagram or frame was dropped so far.
    pub fn drops(&self) -> Drops {
        let fw = self.vehicle.autopilot().link_stats();
        Drops {
            net: self.link.net_stats(),
            no_peer_slot: self.stats.datagrams_no_peer_slot,
            intake_limit_steps: self.stats.intake_limit_steps,
            firmware_dropped: u64::from(fw.frames_dropped),
            outbox_full: u64::from(fw.frames_not_sent),
            acks_unsaved: self.acks.dropped,
        }
    }

    /// Hand the changed store to the writer (or, without one, write it here).
    fn persist_params(&mut self) {
        let Some(file) = &self.params else {
            return;
        };
        let text = file.render(self.vehicle.autopilot().params());
        match &self.writer {
            Some(w) => w.submit(self.acks.next_generation(), text),
            None => match file.write(&text) {
                Ok(()) => self.stats.param_saves += 1,
                Err(e) => {
                    self.stats.param_save_errors += 1;
                    tracing::warn!(
                        "cannot save parameters to {}: {e}; they stay in effect until exit",
                        file.path().display()
                    );
                }
            },
        }
    }

    /// Write the changed plans (`kinds`: `plan_bit`s) durably, in the loop (uploads are rare; the
    /// step waits for the fsync instead of holding datagrams); false if a write failed.
    fn persist_plans(&mut self, kinds: u8) -> bool {
        let mut ok = true;
        for file in &self.plans {
            let kind = file.kind();
            if kinds & plan_bit(kind) == 0 {
                continue;
            }
            let ap = self.vehicle.autopilot();
            let start = if kind == PlanKind::Mission {
                ap.mission().store().start_seq()
            } else {
                0
            };
            let text = file.render(ap.plan_items(kind), start);
            match file.write(&text) {
                Ok(()) => self.stats.plan_saves += 1,
                Err(e) => {
                    ok = false;
                    self.stats.plan_save_errors += 1;
                    tracing::warn!(
                        "cannot save the {} to {}: {e}; its MISSION_ACK is dropped (not \
                         acknowledged), the plan stays in effect until exit",
                        kind.name().to_ascii_lowercase(),
                        file.path().display()
                    );
                }
            }
        }
        ok
    }

    /// Write the signing state now (due, or at exit); a failure is warned and counted.
    pub fn save_signing(&mut self) {
        let Some(store) = &self.signing else {
            return;
        };
        let record = self.vehicle.autopilot().signing_record();
        match store.store(record.as_ref().map(|r| &r[..])) {
            Ok(()) => self.stats.signing_saves += 1,
            Err(e) => {
                self.stats.signing_save_errors += 1;
                tracing::warn!(
                    "cannot save the signing state to {}: {e}; a restart may accept frames \
                     replayed from before it",
                    store.path().display()
                );
            }
        }
    }

    /// The writer's progress (saves and errors into the counters).
    fn param_progress(&mut self) -> Progress {
        let Some(w) = &self.writer else {
            return Progress::default();
        };
        let p = w.progress();
        self.stats.param_saves = p.saves;
        self.stats.param_save_errors = p.errors;
        p
    }

    /// Send the held replies whose store is on disk.
    fn release_acks(&mut self, p: &Progress) {
        let link = &mut self.link;
        let mut sent = 0;
        self.acks.release(p, |endpoint, addr, bytes| {
            link.send(endpoint, addr, bytes);
            sent += 1;
        });
        self.stats.datagrams_out += sent;
    }

    fn note_log(&mut self, r: std::io::Result<()>) {
        if let Err(e) = r {
            if self.stats.log_errors == 0 {
                tracing::warn!("cannot write the run's logs: {e}");
            }
            self.stats.log_errors += 1;
        }
    }
}

/// Steps between two checks of the log bounds (1 s simulated; a check costs a directory
/// listing and a statvfs).
pub const LOG_CHECK_EVERY_STEPS: u64 = 1000;

/// Where the logs are and their bounds.
struct LogGuard {
    dir: PathBuf,
    current: String,
    bounds: LogBounds,
    /// Wall clock of the last check (at a high speedup a simulated second is a few ms).
    checked: Option<Instant>,
}

/// Least wall-clock time between two checks of the log bounds.
const LOG_CHECK_MIN_WALL: Duration = Duration::from_millis(250);

/// What the logs lost once they stopped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogLoss {
    /// Simulated time [s] and why, once stopped.
    pub stopped: Option<(f64, String)>,
    /// tlog frames not written since.
    pub frames: u64,
    /// CSV rows not written since.
    pub rows: u64,
}

/// Where datagrams and frames were dropped, in the order they meet them: the kernel's socket
/// receive buffers, the sockets' oversize check, the loop's bounded inbound queue, the peer
/// table, the firmware (unreadable or not for this vehicle), then outbound: the firmware's
/// transmit queue, the outbound channels, the OS. The per-step intake limit drops nothing (the
/// excess waits); the steps that reached it are counted. Simulated link loss is reported apart.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Drops {
    /// The transport's counters (socket buffer, oversize, queues, send errors).
    pub net: NetStats,
    /// Datagrams from senders the peer table had no slot for.
    pub no_peer_slot: u64,
    /// Steps that took the most datagrams a step takes.
    pub intake_limit_steps: u64,
    /// Frames (or runs of bytes) the firmware dropped: garbage, bad CRC, unknown id, other target.
    pub firmware_dropped: u64,
    /// Frames the firmware could not queue (its transmit queue was full).
    pub outbox_full: u64,
    /// PARAM_VALUE replies dropped because their store write failed.
    pub acks_unsaved: u64,
}

impl Drops {
    /// Everything dropped (the intake limit drops nothing).
    pub fn total(&self) -> u64 {
        let n = &self.net;
        n.rx_socket_drops.unwrap_or(0)
            + n.rx_oversize
            + n.rx_queue_full
            + self.no_peer_slot
            + self.firmware_dropped
            + self.outbox_full
            + n.tx_queue_full
            + n.tx_errors
            + self.acks_unsaved
    }

    /// The counts since `before`.
    pub fn since(&self, before: &Drops) -> Drops {
        let (n, b) = (&self.net, &before.net);
        Drops {
            net: NetStats {
                rx_socket_drops: match (n.rx_socket_drops, b.rx_socket_drops) {
                    (Some(a), Some(b)) => Some(a.saturating_sub(b)),
                    (a, _) => a,
                },
                rx_oversize: n.rx_oversize.saturating_sub(b.rx_oversize),
                rx_queue_full: n.rx_queue_full.saturating_sub(b.rx_queue_full),
                tx_queue_full: n.tx_queue_full.saturating_sub(b.tx_queue_full),
                tx_errors: n.tx_errors.saturating_sub(b.tx_errors),
                ..*n
            },
            no_peer_slot: self.no_peer_slot.saturating_sub(before.no_peer_slot),
            intake_limit_steps: self
                .intake_limit_steps
                .saturating_sub(before.intake_limit_steps),
            firmware_dropped: self
                .firmware_dropped
                .saturating_sub(before.firmware_dropped),
            outbox_full: self.outbox_full.saturating_sub(before.outbox_full),
            acks_unsaved: self.acks_unsaved.saturating_sub(before.acks_unsaved),
        }
    }
}

impl std::fmt::Display for Drops {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = &self.net;
        match n.rx_socket_drops {
            Some(d) => write!(f, "in: {d} socket receive buffer full, ")?,
            None => write!(f, "in: socket receive buffer not measured, ")?,
        }
        write!(
            f,
            "{} oversize, {} loop queue full, {} no peer slot, {} by the firmware \
             (unreadable or not for it); intake limit reached in {} steps (excess waited); \
             out: {} firmware queue full, {} outbound queue full, {} send errors, \
             {} PARAM_VALUE unsaved",
            n.rx_oversize,
            n.rx_queue_full,
            self.no_peer_slot,
            self.firmware_dropped,
            self.intake_limit_steps,
            self.outbox_full,
            n.tx_queue_full,
            n.tx_errors,
            self.acks_unsaved
        )
    }
}

/// A PARAM_VALUE frame (the firmware's reply to a PARAM_SET, also to reads and lists).
fn is_mission_ack(frame: &[u8]) -> bool {
    matches!(
        firmware_core::link::wire::Frames::new(frame).next(),
        Some(Ok(f)) if f.msgid == <mavlink::dialects::common::MISSION_ACK_DATA as mavlink::MessageData>::ID
    )
}

fn is_param_value(frame: &[u8]) -> bool {
    matches!(
        firmware_core::link::wire::Frames::new(frame).next(),
        Some(Ok(f)) if f.msgid == <mavlink::dialects::common::PARAM_VALUE_DATA as mavlink::MessageData>::ID
    )
}

/// What the autopilot reports about itself, for the CSV.
fn firmware_view(v: &Vehicle) -> FirmwareView {
    let ap = v.autopilot();
    let st = ap.status();
    let fc = ap.flight_controller();
    FirmwareView {
        effort: Some(fc.last_effort()),
        setpoint: st.setpoint.map(|sp| (sp.position_enu_m, sp.yaw_rad)),
        target_enu_m: Some(fc.status().target_enu_m),
        attitude_sp_rad: Some(fc.status().attitude_sp_rad),
        medium: Some((st.medium.name(), st.medium.number())),
        flight_mode: Some(st.mode.to_string()),
        armed: Some(st.armed),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::net::{Datagram, EndpointConfig, MAX_PEERS_PER_ENDPOINT};
    use crate::plant::{Plant, VehicleParams};
    use crate::sim::clock::WallPacer;
    use crate::sim::vehicle::floating_at_home;
    use firmware_core::autopilot::{Autopilot, BootConfig};
    use firmware_core::link::wire::gcs;
    use mavlink::dialects::common as mav;
    use std::net::SocketAddr;

    /// A link that delivers scripted datagrams at given simulated times and records what is sent
    /// (and, with `watch`, the file's text at the moment each PARAM_VALUE leaves).
    struct ScriptedLink {
        script: std::collections::VecDeque<(u64, Datagram)>,
        sent: Vec<(u64, usize, SocketAddr, Vec<u8>)>,
        now_us: u64,
        watch: Option<std::path::PathBuf>,
        param_values: Vec<(String, f32, String)>,
    }

    impl Link for ScriptedLink {
        fn recv(&mut self, now_us: u64) -> Option<Datagram> {
            self.now_us = now_us;
            match self.script.front() {
                Some((at, _)) if *at <= now_us => self.script.pop_front().map(|(_, d)| d),
                _ => None,
            }
        }
        fn send(&mut self, endpoint: usize, addr: SocketAddr, bytes: &[u8]) {
            self.sent
                .push((self.now_us, endpoint, addr, bytes.to_vec()));
            let Some(path) = &self.watch else { return };
            for f in firmware_core::link::wire::Frames::new(bytes).flatten() {
                if let Ok(mav::MavMessage::PARAM_VALUE(p)) = f.parse() {
                    let name = p.param_id.to_str().unwrap_or("").to_string();
                    let on_disk = std::fs::read_to_string(path).unwrap_or_default();
                    self.param_values.push((name, p.param_value, on_disk));
                }
            }
        }
    }

    /// Never sleeps: as fast as possible.
    struct Unpaced;
    impl Pacer for Unpaced {
        fn wait_until(&mut self, _sim_us: u64) {}
    }

    /// Sleeps 1 ms every 20 ms of simulated time.
    struct Naps;
    impl Pacer for Naps {
        fn wait_until(&mut self, sim_us: u64) {
            if sim_us.is_multiple_of(20_000) {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    }

    /// Sleeps a pseudo-random few hundred microseconds at pseudo-random steps: wall-clock jitter.
    struct Jittery(u64);
    impl Pacer for Jittery {
        fn wait_until(&mut self, _sim_us: u64) {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            if (self.0 >> 60) == 0 {
                std::thread::sleep(Duration::from_micros((self.0 >> 32) % 400));
            }
        }
    }

    fn endpoints() -> Vec<EndpointConfig> {
        let a = |s: &str| s.parse::<SocketAddr>().unwrap();
        vec![
            EndpointConfig {
                name: "gcs".into(),
                bind: a("127.0.0.1:0"),
                default_remote: a("127.0.0.1:14550"),
            },
            EndpointConfig {
                name: "sdk".into(),
                bind: a("127.0.0.1:0"),
                default_remote: a("127.0.0.1:14540"),
            },
        ]
    }

    fn frame(seq: u8, msg: &mav::MavMessage) -> Vec<u8> {
        gcs::frame(seq, msg).raw_bytes().to_vec()
    }

    fn command(seq: u8, command: mav::MavCmd, p: [f32; 7]) -> Vec<u8> {
        frame(seq, &gcs::command_long(command, p, 1, 1))
    }

    fn gcs_heartbeat(seq: u8) -> Vec<u8> {
        frame(seq, &gcs::heartbeat())
    }

    /// The same inputs every time: a ground station and an SDK client that greet, arm (forced),
    /// take off, and one datagram of garbage, each at a fixed simulated time.
    fn script() -> std::collections::VecDeque<(u64, Datagram)> {
        let gcs: SocketAddr = "127.0.0.1:14550".parse().unwrap();
        let sdk: SocketAddr = "127.0.0.1:51234".parse().unwrap();
        let d = |endpoint, addr, bytes| Datagram {
            endpoint,
            addr,
            bytes,
        };
        let mut garbage = gcs_heartbeat(9);
        garbage[6] ^= 0x5A; // bad CRC
        garbage.extend_from_slice(&[0xFD, 0x09, 0x00]); // truncated
        vec![
            (100_000, d(0, gcs, gcs_heartbeat(0))),
            (150_000, d(1, sdk, gcs_heartbeat(0))),
            (
                300_000,
                d(
                    0,
                    gcs,
                    command(
                        1,
                        mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                        [1.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                    ),
                ),
            ),
            (
                350_000,
                d(
                    1,
                    sdk,
                    command(
                        1,
                        mav::MavCmd::MAV_CMD_NAV_TAKEOFF,
                        [f32::NAN, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 2.0],
                    ),
                ),
            ),
            (400_000, d(0, gcs, garbage)),
            (1_100_000, d(0, gcs, gcs_heartbeat(2))),
        ]
        .into()
    }

    type Outcome = (
        Vec<u8>,
        Vec<u8>,
        Vec<(u64, usize, SocketAddr, Vec<u8>)>,
        LoopStats,
    );

    /// A floating vehicle's loop over `script`; with `store`, a parameter store in that
    /// directory whose PARAM_VALUE departures the link watches.
    fn runner(
        script: std::collections::VecDeque<(u64, Datagram)>,
        store: Option<&std::path::Path>,
    ) -> Runner<ScriptedLink, Vec<u8>> {
        runner_with(
            Autopilot::new(BootConfig::new(1, 38.867, 121.531, 0.0)),
            script,
            store,
        )
    }

    /// A loop over `autopilot` at home and the scripted link, logging into memory.
    fn scripted_runner(autopilot: Autopilot) -> Runner<ScriptedLink, Vec<u8>> {
        runner_with(autopilot, script(), None)
    }

    fn runner_with(
        autopilot: Autopilot,
        script: std::collections::VecDeque<(u64, Datagram)>,
        store: Option<&std::path::Path>,
    ) -> Runner<ScriptedLink, Vec<u8>> {
        let params = VehicleParams::chen2019();
        let plant = Plant::new(params.clone(), floating_at_home(&params));
        let store = store.map(|dir| ParamFile::new(dir, autopilot.params().clone()));
        let vehicle = Vehicle::new(plant, autopilot).unwrap();
        let link = ScriptedLink {
            script,
            sent: Vec::new(),
            now_us: 0,
            watch: store.as_ref().map(|s| s.path().to_path_buf()),
            param_values: Vec::new(),
        };
        Runner::new(
            vehicle,
            link,
            PeerTable::new(&endpoints(), MAX_PEERS_PER_ENDPOINT),
            TlogWriter::new(Vec::new()),
            StateCsv::new(Vec::new()).unwrap(),
            store,
            1_700_000_000_000_000,
            10,
        )
    }

    /// Link time = simulated time x a factor (1e-3: the wall clock of a run at 1000x).
    struct ScaledLinkClock(f64);
    impl LinkClock for ScaledLinkClock {
        fn now_us(&mut self, sim_us: u64) -> u64 {
            (sim_us as f64 * self.0) as u64
        }
    }

    /// The scripted run with link time = simulated time: the link clock is an input like the
    /// datagrams (what ground stations see of a fast run depends on it on purpose, see
    /// `Telemetry`), so a scripted one keeps the run a function of its inputs.
    fn run_with(pacer: &mut dyn Pacer, until_us: u64) -> Outcome {
        run_with_clock(pacer, until_us, Box::new(ScaledLinkClock(1.0))).0
    }

    /// The scripted run with `clock` as the link clock; also the final status.
    fn run_with_clock(
        pacer: &mut dyn Pacer,
        until_us: u64,
        clock: Box<dyn LinkClock>,
    ) -> (Outcome, firmware_core::autopilot::AutopilotStatus) {
        let mut runner = runner(script(), None).with_link_clock(clock);
        let stop = AtomicBool::new(false);
        assert_eq!(
            runner.run(pacer, &stop, Some(until_us)),
            StopReason::Duration
        );
        assert_eq!(runner.vehicle().now_us(), until_us);
        let stats = runner.stats();
        let status = runner.vehicle().autopilot().status();
        let sent = std::mem::take(&mut runner.link.sent);
        let (tlog, csv) = runner.finish().unwrap();
        ((tlog, csv, sent, stats), status)
    }

    #[test]
    fn test_link_loss_is_timed_by_the_link_clock_not_by_simulated_time() {
        // GIVEN the scripted ground station (last HEARTBEAT at 1.1 s, the vehicle armed and
        // flying) and 15 s of simulated time, more than FS_LINK_TIMEOUT (10 s)
        let until = 15_000_000;
        // WHEN the loop runs unpaced with a link clock at 1/1000 of simulated time (a run at
        // 1000x, or at inf from its first step: 15 ms of wall time)
        let (_, fast) = run_with_clock(&mut Unpaced, until, Box::new(ScaledLinkClock(1e-3)));
        // THEN the ground station is not lost
        assert!(fast.armed);
        assert!(!fast.link_lost, "{fast:?}");
        // WHEN the link clock runs with simulated time (a run at 1x)
        let (_, real) = run_with_clock(&mut Unpaced, until, Box::new(ScaledLinkClock(1.0)));
        // THEN it is, and the failsafe acts (FS_LINK_ACT 2: RTL)
        assert!(real.link_lost, "{real:?}");
        assert_eq!(
            real.mode,
            firmware_core::autopilot::flight_mode::FlightMode::Rtl
        );
    }

    #[test]
    fn test_pacing_does_not_change_what_is_computed() {
        // GIVEN the same scripted inputs at the same simulated times
        // WHEN the loop runs unpaced, with random wall-clock jitter, and at a real speedup
        let until = 1_500_000;
        let fast = run_with(&mut Unpaced, until);
        let jitter = run_with(&mut Jittery(7), until);
        let paced = run_with(&mut WallPacer::new(30.0), until);
        // THEN states, logs and every datagram sent are identical, byte for byte
        for other in [&jitter, &paced] {
            assert!(fast.0 == other.0, "tlogs differ");
            assert!(fast.1 == other.1, "state CSVs differ");
            assert!(fast.2 == other.2, "sent datagrams differ");
            assert_eq!(fast.3, other.3);
        }
        // 1.5 s at 1 kHz, a row every 10 steps, plus the header.
        let csv = String::from_utf8_lossy(&fast.1);
        assert_eq!(csv.lines().count(), 151);
        // What was compared is a flight, not a vehicle at rest: armed, taking off.
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let last: Vec<&str> = csv.lines().last().unwrap().split(',').collect();
        let col = |n: &str| last[header.iter().position(|h| *h == n).unwrap()];
        assert_eq!(col("armed"), "1");
        assert!(
            col("z_m").parse::<f64>().unwrap() > 0.5,
            "z = {}",
            col("z_m")
        );
    }

    #[test]
    fn test_the_live_view_changes_nothing_computed() {
        // GIVEN the scripted flight, once without a view and once with one whose server wants
        // every snapshot it can get (a thread that asks and takes as fast as it can)
        let until = 1_500_000;
        let plain = run_with(&mut Unpaced, until);
        let shared = std::sync::Arc::new(crate::view::publisher::Shared::default());
        let mut runner = runner(script(), None).with_link_clock(Box::new(ScaledLinkClock(1.0)));
        runner.set_view(crate::view::Publisher::new(shared.clone()));
        let done = AtomicBool::new(false);
        let (taken, texts) = std::thread::scope(|s| {
            let server = s.spawn(|| {
                let (mut taken, mut texts) = (0u64, 0usize);
                while !done.load(Ordering::Relaxed) {
                    shared.wanted.store(true, Ordering::Relaxed);
                    let mut slot = shared.slot.lock().unwrap();
                    taken += u64::from(slot.state.take().is_some());
                    texts += slot.texts.len();
                    slot.texts.clear();
                    slot.track.clear();
                    drop(slot);
                    std::thread::yield_now();
                }
                (taken, texts)
            });
            // Sleeps now and then so that the server thread gets to run even on a loaded
            // machine (pacing changes nothing computed: the test above).
            runner.run(&mut Naps, &AtomicBool::new(false), Some(until));
            done.store(true, Ordering::Relaxed);
            server.join().unwrap()
        });
        // THEN the view saw the flight...
        assert!(taken > 0);
        assert!(texts > 0, "no STATUSTEXT reached the view");
        // ...AND states, logs and every datagram sent are those of the run without it
        let stats = runner.stats();
        let sent = std::mem::take(&mut runner.link.sent);
        let (tlog, csv) = runner.finish().unwrap();
        assert!(plain.0 == tlog, "tlogs differ");
        assert!(plain.1 == csv, "state CSVs differ");
        assert!(plain.2 == sent, "sent datagrams differ");
        assert_eq!(plain.3, stats);
    }

    #[test]
    fn test_signing_on_each_endpoint_gets_its_link_id_and_the_tlog_no_signatures() {
        // GIVEN a vehicle with a signing key and the scripted (unsigned) ground stations
        let mut autopilot = Autopilot::new(BootConfig::new(1, 38.867, 121.531, 0.0));
        assert!(autopilot.set_signing_key(&[0x33; 32]));
        let mut runner = scripted_runner(autopilot);
        // WHEN it runs
        let stop = AtomicBool::new(false);
        runner.run(&mut Unpaced, &stop, Some(1_500_000));
        // THEN every datagram out is signed, with the link id of its endpoint
        let sent = std::mem::take(&mut runner.link.sent);
        assert!(sent.iter().any(|s| s.1 == 0) && sent.iter().any(|s| s.1 == 1));
        for (_, endpoint, _, bytes) in &sent {
            let f = firmware_core::link::wire::Frames::new(bytes)
                .next()
                .unwrap()
                .unwrap();
            assert_eq!(f.signature().map(|b| b[0] as usize), Some(*endpoint));
        }
        // AND the unsigned arm and takeoff were not obeyed, and were counted
        let fw = runner.vehicle().autopilot().link_stats();
        assert!(!runner.vehicle().autopilot().is_armed());
        assert_eq!(fw.signing.unsigned, 5);
        // AND the tlog holds every frame, none signed
        let (tlog_bytes, _) = runner.finish().unwrap();
        let recs: Vec<_> = tlog::records(&tlog_bytes).collect();
        assert!(recs.len() > 5);
        assert!(recs.iter().all(|r| r.frame[2] & 1 == 0));
    }

    #[test]
    fn test_inbound_datagrams_are_counted_logged_and_peers_learned() {
        let (tlog_bytes, _, sent, stats) = run_with(&mut Unpaced, 1_500_000);
        assert_eq!(stats.datagrams_in, 6);
        // The garbage datagram holds no valid frame; the other five hold one each.
        assert_eq!(stats.datagrams_malformed, 1);
        assert_eq!(stats.frames_in, 5);
        // Inbound frames are in the tlog, stamped boot time + simulated arrival step.
        let recs: Vec<_> = tlog::records(&tlog_bytes).collect();
        let inbound: Vec<_> = recs.iter().filter(|r| r.frame[5] == 255).collect();
        assert_eq!(inbound.len(), 5);
        assert_eq!(inbound[0].unix_time_us, 1_700_000_000_000_000 + 100_000);
        assert_eq!(inbound[4].unix_time_us, 1_700_000_000_000_000 + 1_100_000);
        // The firmware talked (heartbeats, telemetry), and every frame is in the tlog.
        assert!(stats.frames_out > 0);
        let outbound = recs.iter().filter(|r| r.frame[5] == 1).count() as u64;
        assert_eq!(outbound, stats.frames_out);
        // Every outgoing frame went to every peer: the 2 default remotes, and from its first
        // datagram on, the SDK client too.
        assert_eq!(sent.len() as u64, stats.datagrams_out);
        let sdk_client: SocketAddr = "127.0.0.1:51234".parse().unwrap();
        let to_client = sent.iter().filter(|s| s.2 == sdk_client).count() as u64;
        assert!(to_client > 0);
        assert!(sent.iter().all(|s| s.2 != sdk_client || s.0 >= 150_000));
        let after_learned = sent.iter().filter(|s| s.0 >= 150_000).count() as u64;
        let before = sent.len() as u64 - after_learned;
        assert_eq!(before % 2, 0);
        assert_eq!(to_client * 3, after_learned);
    }

    #[test]
    fn test_param_value_leaves_only_once_the_store_is_on_disk() {
        // GIVEN a vehicle with a store, and a ground station that sets MIS_CEILING three times
        // (two in one step)
        let dir = tempfile::tempdir().unwrap();
        let gcs: SocketAddr = "127.0.0.1:14550".parse().unwrap();
        let set = |seq: u8, v: f32| Datagram {
            endpoint: 0,
            addr: gcs,
            bytes: frame(
                seq,
                &mav::MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
                    param_value: v,
                    target_system: 1,
                    target_component: 1,
                    param_id: "MIS_CEILING".into(),
                    param_type: mav::MavParamType::MAV_PARAM_TYPE_REAL32,
                }),
            ),
        };
        let mut runner = runner(
            vec![
                (100_000, set(0, 45.5)),
                (100_000, set(1, 40.0)),
                (200_000, set(2, 42.25)),
            ]
            .into(),
            Some(dir.path()),
        );
        // WHEN the loop runs as fast as it can (steps take far less than an fsync)
        let stop = AtomicBool::new(false);
        runner.run(&mut Unpaced, &stop, Some(1_000_000));
        runner.finish_params();
        // THEN every PARAM_VALUE of MIS_CEILING left when the file already held that value, or
        // one set after it (two sets in one step share one save)
        let order = [45.5f32, 40.0, 42.25];
        let seen: Vec<_> = runner
            .link
            .param_values
            .iter()
            .filter(|(n, _, _)| n == "MIS_CEILING")
            .collect();
        assert_eq!(
            seen.len(),
            3 * 2,
            "three replies to two default remotes: {seen:?}"
        );
        for (_, v, on_disk) in &seen {
            let acked = order.iter().position(|o| o == v).unwrap();
            let stored = order
                .iter()
                .position(|o| on_disk.contains(&format!("MIS_CEILING = {o:?}\n")));
            assert!(
                stored.is_some_and(|s| s >= acked),
                "{v} sent before saved:\n{on_disk}"
            );
        }
        let st = runner.stats();
        assert_eq!(st.param_acks_held, 6);
        assert_eq!((st.param_acks_dropped, st.param_save_errors), (0, 0));
        assert!(st.param_saves >= 1 && st.param_saves <= 2, "{st:?}");
    }
}
