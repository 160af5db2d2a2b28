//! The live 3D view in the browser (docs/view.md): `sitl run --view`, `sitl scenario --view`,
//! `sitl view FILE`. Read-only by design: the page shows, it cannot command.
//!
//! - [`schema`]: the stream's JSON messages (versioned, documented in docs/view.md).
//! - [`publisher`]: the lock-step loop's side: a snapshot when the server asks, never waiting.
//! - [`server`]: axum (HTTP + WebSocket) on its own thread's tokio runtime; the page and its
//!   libraries embedded in the binary from sitl/assets/view/.
//! - [`recording`]: a state CSV or a tlog read back as the view's states.

pub mod publisher;
pub mod recording;
pub mod schema;
pub mod server;

use anyhow::Context;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

pub use publisher::Publisher;
pub use server::{Source, ViewServer};

/// `--view` without an address.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";

/// Arguments of `sitl view`.
#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {
    /// A state CSV (from `sitl run`, `sitl scenario`, `sitl campaign --rerun`) or a tlog
    /// (`*.tlog`, from `sitl run`: the vehicle's telemetry).
    pub file: PathBuf,
    /// Where the page is served.
    #[arg(long, value_name = "ADDR:PORT", default_value = DEFAULT_ADDR)]
    pub view: SocketAddr,
    /// Vehicle parameters (for the transition layer's thickness and the arm length drawn).
    #[command(flatten)]
    pub params: crate::cli::ParamArgs,
}

/// Start the server for a running vehicle at `addr`; the publisher goes to the loop.
pub fn start_live(addr: SocketAddr, name: &str) -> anyhow::Result<(ViewServer, Publisher)> {
    warn_if_exposed(addr);
    let shared = Arc::new(publisher::Shared::default());
    let server = ViewServer::start(
        addr,
        Source::Live {
            shared: shared.clone(),
            name: name.to_string(),
        },
    )?;
    Ok((server, Publisher::new(shared)))
}

/// Start the server for a state CSV or a tlog at `addr`.
pub fn start_recording(
    addr: SocketAddr,
    file: &std::path::Path,
    vehicle: &crate::plant::VehicleParams,
) -> anyhow::Result<ViewServer> {
    warn_if_exposed(addr);
    let recording::Loaded {
        frames,
        texts,
        rows,
    } = recording::read_file(file, vehicle.medium.eps_m)?;
    let scene = schema::Scene {
        layer_eps_m: vehicle.medium.eps_m,
        arm_length_m: vehicle.vehicle.arm_length_m,
        // The sea these parameters draw (a scenario's, or `--overlay` the run's).
        surface: schema::Surface::of(
            &vehicle.surface.resolve(vehicle.environment.seed),
            vehicle.medium.gravity_m_s2,
        ),
        ..schema::Scene::default()
    };
    let server = ViewServer::start(
        addr,
        Source::Recording {
            name: file.display().to_string(),
            scene: Box::new(scene),
            frames,
            texts,
            rows,
        },
    )?;
    Ok(server)
}

/// The page is read-only, but what it shows (position, mission, fence) is nobody else's
/// business: say so when it is served beyond this machine.
fn warn_if_exposed(addr: SocketAddr) {
    if !addr.ip().is_loopback() {
        tracing::warn!(
            "view: serving on {addr}, beyond this machine: anyone who reaches it sees the \
             vehicle (read-only); prefer 127.0.0.1 and `ssh -L` (docs/view.md)"
        );
        eprintln!(
            "warning: --view {addr} is not a loopback address: the view is reachable from other \
             machines (read-only, unauthenticated)"
        );
    }
}

/// `sitl view FILE`: serve the recording until Ctrl-C or SIGTERM.
pub fn main(args: ViewArgs) -> anyhow::Result<()> {
    let vehicle = args.params.load()?;
    let server = start_recording(args.view, &args.file, &vehicle)?;
    say(format_args!("view http://{}/", server.local_addr()));
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start a runtime to wait for Ctrl-C")?;
    rt.block_on(wait_for_stop());
    Ok(())
}

/// Ctrl-C or SIGTERM.
pub async fn wait_for_stop() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        if let Ok(mut term) = signal(SignalKind::terminate()) {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            return;
        }
    }
    let _ = tokio::signal::ctrl_c().await;
}

/// A status line on stdout, `sitl: ...` (as `sitl run` prints them).
pub fn say(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "sitl: {args}");
    let _ = out.flush();
}
