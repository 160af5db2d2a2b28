//! The view's HTTP and WebSocket server: axum on a tokio runtime of its own thread, so neither
//! the lock-step loop nor the MAVLink sockets' runtime ever waits for a browser. Read-only: the
//! page and its assets (embedded in the binary) and one stream of JSON messages; what a client
//! sends is read (so its connection stays healthy), size-limited and ignored, and a client that
//! keeps sending is closed.

use super::publisher::Shared;
use super::schema::{Hello, Recording, Scene, State, Text, TrackPoint, Update, SCHEMA_VERSION};
use axum::extract::ws::{Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State as AxState};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use std::collections::VecDeque;
use std::io;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::broadcast;

/// Snapshots per wall-clock second asked of the loop (what a browser draws smoothly).
pub const UPDATE_HZ: u64 = 30;
/// Viewers at once; more are refused (503).
pub const MAX_CLIENTS: usize = 32;
/// Largest message or frame a client may send [bytes]; a larger one closes its connection.
pub const MAX_CLIENT_MESSAGE_BYTES: usize = 1024;
/// Messages a client may send before it is closed (the page sends none).
pub const MAX_CLIENT_MESSAGES: u64 = 64;
/// Updates queued per client; a client further behind skips them (counted as dropped).
const CLIENT_QUEUE: usize = 16;
/// A client that takes longer than this to accept one message is closed.
const SEND_TIMEOUT: Duration = Duration::from_secs(10);
/// Path points kept for a client that connects late.
const HISTORY_TRACK: usize = 20_000;
/// STATUSTEXTs kept for a client that connects late.
const HISTORY_TEXTS: usize = 100;

/// What the page shows.
pub enum Source {
    /// A running vehicle, through the loop's [`Shared`] slot.
    Live {
        /// The slot.
        shared: Arc<Shared>,
        /// What runs (for the page's title).
        name: String,
    },
    /// A recording, sent whole to each client.
    Recording {
        /// The file.
        name: String,
        /// Its scene (boxed: the sea's components make it the large variant).
        scene: Box<Scene>,
        /// Its states, decimated.
        frames: Vec<State>,
        /// Its STATUSTEXTs (tlogs).
        texts: Vec<Text>,
        /// Rows in the file.
        rows: usize,
    },
}

/// Counters of the server.
#[derive(Debug, Default)]
pub struct ServerStats {
    /// Viewers connected now.
    pub clients: AtomicUsize,
    /// Viewers refused (too many at once).
    pub refused: AtomicU64,
    /// Updates built from the loop's snapshots.
    pub updates: AtomicU64,
    /// Messages sent to viewers.
    pub sent: AtomicU64,
    /// Updates a slow viewer skipped.
    pub dropped: AtomicU64,
    /// Messages viewers sent (ignored).
    pub ignored: AtomicU64,
}

#[derive(Default)]
struct History {
    track: VecDeque<TrackPoint>,
    texts: VecDeque<Text>,
    scene: Scene,
    state: Option<State>,
}

struct App {
    name: String,
    live: bool,
    history: Mutex<History>,
    recording: Option<Utf8Bytes>,
    tx: broadcast::Sender<Utf8Bytes>,
    stats: Arc<ServerStats>,
}

impl App {
    fn hello(&self) -> Utf8Bytes {
        let h = self.history.lock().unwrap_or_else(|e| e.into_inner());
        let hello = Hello {
            kind: "hello",
            v: SCHEMA_VERSION,
            source: if self.live { "live" } else { "recording" },
            name: &self.name,
            scene: &h.scene,
            track: h.track.iter().copied().collect(),
            texts: h.texts.iter().cloned().collect(),
            state: h.state.as_ref(),
        };
        Utf8Bytes::from(serde_json::to_string(&hello).unwrap_or_default())
    }
}

/// The running server; dropping it stops it.
pub struct ViewServer {
    local: SocketAddr,
    stats: Arc<ServerStats>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl ViewServer {
    /// Bind `addr` now (a port in use is an error here, with its address) and serve `source`
    /// from a thread of its own.
    pub fn start(addr: SocketAddr, source: Source) -> io::Result<Self> {
        let listener = std::net::TcpListener::bind(addr)
            .map_err(|e| io::Error::new(e.kind(), format!("view: cannot bind {addr}: {e}")))?;
        listener.set_nonblocking(true)?;
        let local = listener.local_addr()?;
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()?;
        let stats = Arc::new(ServerStats::default());
        let (tx, _) = broadcast::channel(CLIENT_QUEUE);
        let (name, live, shared, history, recording) = match source {
            Source::Live { shared, name } => (name, true, Some(shared), History::default(), None),
            Source::Recording {
                name,
                scene,
                frames,
                texts,
                rows,
            } => {
                let rec = Recording {
                    kind: "recording",
                    v: SCHEMA_VERSION,
                    frames: &frames,
                    texts: &texts,
                    rows,
                };
                let json = serde_json::to_string(&rec).map_err(io::Error::other)?;
                let history = History {
                    scene: *scene,
                    state: frames.first().cloned(),
                    ..History::default()
                };
                (name, false, None, history, Some(Utf8Bytes::from(json)))
            }
        };
        let app = Arc::new(App {
            name,
            live,
            history: Mutex::new(history),
            recording,
            tx,
            stats: stats.clone(),
        });
        let (shutdown, stop) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("sitl-view".into())
            .spawn(move || {
                runtime.block_on(async move {
                    let listener = match tokio::net::TcpListener::from_std(listener) {
                        Ok(l) => l,
                        Err(e) => {
                            tracing::warn!("view: {e}");
                            return;
                        }
                    };
                    if let Some(shared) = shared {
                        tokio::spawn(hub(app.clone(), shared));
                    }
                    let router = Router::new()
                        .route("/", get(index))
                        .route("/assets/{name}", get(asset))
                        .route("/ws", get(ws_handler))
                        .with_state(app);
                    tokio::select! {
                        r = axum::serve(listener, router) => {
                            if let Err(e) = r {
                                tracing::warn!("view server stopped: {e}");
                            }
                        }
                        _ = stop => {}
                    }
                });
            })?;
        Ok(Self {
            local,
            stats,
            shutdown: Some(shutdown),
            thread: Some(thread),
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// The server's counters.
    pub fn stats(&self) -> &ServerStats {
        &self.stats
    }

    /// The counters in one line, for the exit summary.
    pub fn summary(&self) -> String {
        let s = &self.stats;
        let n = |c: &AtomicU64| c.load(Ordering::Relaxed);
        format!(
            "{} updates, {} messages sent, {} skipped by slow viewers, {} viewers refused, \
             {} client messages ignored",
            n(&s.updates),
            n(&s.sent),
            n(&s.dropped),
            n(&s.refused),
            n(&s.ignored)
        )
    }
}

impl Drop for ViewServer {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Ask the loop for a snapshot UPDATE_HZ times a second; turn each into one JSON update that
/// every client gets (a broadcast: sending never waits for a client).
async fn hub(app: Arc<App>, shared: Arc<Shared>) {
    let mut tick = tokio::time::interval(Duration::from_millis(1000 / UPDATE_HZ));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        tick.tick().await;
        let (state, track, texts, scene) = {
            let mut s = shared.slot.lock().unwrap_or_else(|e| e.into_inner());
            (
                s.state.take(),
                std::mem::take(&mut s.track),
                std::mem::take(&mut s.texts),
                s.scene.take(),
            )
        };
        shared.wanted.store(true, Ordering::Relaxed);
        let Some(state) = state else {
            continue;
        };
        let skipped = shared.busy.load(Ordering::Relaxed) + shared.overflow.load(Ordering::Relaxed);
        let json = {
            let mut h = app.history.lock().unwrap_or_else(|e| e.into_inner());
            h.track.extend(track.iter().copied());
            while h.track.len() > HISTORY_TRACK {
                h.track.pop_front();
            }
            h.texts.extend(texts.iter().cloned());
            while h.texts.len() > HISTORY_TEXTS {
                h.texts.pop_front();
            }
            if let Some(s) = &scene {
                h.scene = s.clone();
            }
            let update = Update {
                kind: "state",
                v: SCHEMA_VERSION,
                state: &state,
                track: &track,
                texts: &texts,
                scene: scene.as_ref(),
                skipped,
            };
            let json = serde_json::to_string(&update).unwrap_or_default();
            h.state = Some(state);
            json
        };
        app.stats.updates.fetch_add(1, Ordering::Relaxed);
        // No receiver (no viewer) is not an error.
        let _ = app.tx.send(Utf8Bytes::from(json));
    }
}

/// The embedded page and libraries (sitl/assets/view/, see its README for versions).
const ASSETS: &[(&str, &str, &[u8])] = &[
    (
        "view.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../assets/view/view.js"),
    ),
    (
        "view.css",
        "text/css; charset=utf-8",
        include_bytes!("../../assets/view/view.css"),
    ),
    (
        "three.module.min.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../assets/view/three.module.min.js"),
    ),
    (
        "three.core.min.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../assets/view/three.core.min.js"),
    ),
    (
        "OrbitControls.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../assets/view/OrbitControls.js"),
    ),
    (
        "three-LICENSE.txt",
        "text/plain; charset=utf-8",
        include_bytes!("../../assets/view/three-LICENSE.txt"),
    ),
];

const INDEX_HTML: &str = include_str!("../../assets/view/index.html");

async fn index() -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        INDEX_HTML,
    )
        .into_response()
}

async fn asset(Path(name): Path<String>) -> Response {
    match ASSETS.iter().find(|(n, _, _)| *n == name) {
        Some((_, mime, bytes)) => ([(header::CONTENT_TYPE, *mime)], *bytes).into_response(),
        None => (StatusCode::NOT_FOUND, "no such asset").into_response(),
    }
}

/// Decrements the viewer count when a connection ends (or its upgrade fails).
struct ClientSlot(Arc<ServerStats>);

impl Drop for ClientSlot {
    fn drop(&mut self) {
        self.0.clients.fetch_sub(1, Ordering::Relaxed);
    }
}

async fn ws_handler(ws: WebSocketUpgrade, AxState(app): AxState<Arc<App>>) -> Response {
    let n = app.stats.clients.fetch_add(1, Ordering::Relaxed);
    let slot = ClientSlot(app.stats.clone());
    if n >= MAX_CLIENTS {
        app.stats.refused.fetch_add(1, Ordering::Relaxed);
        return (StatusCode::SERVICE_UNAVAILABLE, "too many viewers").into_response();
    }
    ws.max_message_size(MAX_CLIENT_MESSAGE_BYTES)
        .max_frame_size(MAX_CLIENT_MESSAGE_BYTES)
        .on_upgrade(move |socket| client(socket, app, slot))
}

async fn send(socket: &mut WebSocket, text: Utf8Bytes, stats: &ServerStats) -> bool {
    match tokio::time::timeout(SEND_TIMEOUT, socket.send(Message::Text(text))).await {
        Ok(Ok(())) => {
            stats.sent.fetch_add(1, Ordering::Relaxed);
            true
        }
        _ => false,
    }
}

/// One viewer: hello (and the recording), then every update; what it sends is ignored.
async fn client(mut socket: WebSocket, app: Arc<App>, _slot: ClientSlot) {
    let stats = &app.stats;
    let mut rx = app.tx.subscribe();
    // A live run's first snapshot brings its scene (the layer, the arms): a viewer that connects
    // before it waits for it, briefly (a loop that has stopped sends none).
    if app.live {
        for _ in 0..200 {
            if app
                .history
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .state
                .is_some()
            {
                break;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
    if !send(&mut socket, app.hello(), stats).await {
        return;
    }
    if let Some(rec) = &app.recording {
        if !send(&mut socket, rec.clone(), stats).await {
            return;
        }
    }
    let mut received = 0u64;
    loop {
        tokio::select! {
            r = rx.recv() => match r {
                Ok(m) => {
                    if !send(&mut socket, m, stats).await {
                        break;
                    }
                }
                Err(broadcast::error::RecvError::Lagged(n)) => {
                    stats.dropped.fetch_add(n, Ordering::Relaxed);
                }
                Err(broadcast::error::RecvError::Closed) => break,
            },
            m = socket.recv() => match m {
                None | Some(Err(_)) | Some(Ok(Message::Close(_))) => break,
                Some(Ok(_)) => {
                    stats.ignored.fetch_add(1, Ordering::Relaxed);
                    received += 1;
                    if received > MAX_CLIENT_MESSAGES {
                        break;
                    }
                }
            },
        }
    }
}
