//! UDP endpoints of the MAVLink vehicle, PX4 SITL's convention: each endpoint is a socket bound to
//! the vehicle's own port that sends to a default remote (a ground station on 14550, an SDK on
//! 14540) and answers every peer that sends to it.
//!
//! Two layers, so the simulation loop is testable without sockets:
//! - [`PeerTable`]: pure data, owned by the loop: which (endpoint, address) pairs hear the vehicle,
//!   and the small index each has for the firmware's per-peer link-loss detection.
//! - [`UdpLink`]: the sockets, on tokio tasks, exchanging datagrams with the loop through bounded
//!   channels. It only moves bytes; it never parses them. Full channels drop and count, and so
//!   does the kernel when a socket's receive buffer is full (read from `/proc/net/udp` on
//!   Linux: [`NetStats::rx_socket_drops`]).

use std::collections::VecDeque;
use std::io;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::{mpsc, Notify};

/// Largest datagram accepted [bytes]. A MAVLink 2 frame is at most 280 bytes; several may share a
/// datagram. Larger datagrams are dropped and counted, never truncated and passed on.
pub const MAX_DATAGRAM_BYTES: usize = 2048;
/// Peers remembered per endpoint, the default remote included.
pub const MAX_PEERS_PER_ENDPOINT: usize = 16;
/// Capacity of each channel between the sockets and the loop [datagrams].
pub const CHANNEL_CAPACITY: usize = 4096;
/// Receive buffer asked of the kernel for each endpoint socket [bytes] (Linux caps it at
/// `net.core.rmem_max`, 4 MiB on the dev machine; the default is ~208 KiB): ~4000 small
/// datagrams, 0.4 s of a 10 k/s flood, so a socket thread descheduled for a moment drops none.
pub const RECV_BUFFER_BYTES: usize = 4 << 20;
/// Outgoing datagrams each destination may have waiting, per class (the vehicle's own messages,
/// replies): a fair share of [`CHANNEL_CAPACITY`] among an endpoint's peers, so a flooding client
/// fills only its own share.
pub const OUT_QUEUE_PER_PEER: usize = CHANNEL_CAPACITY / MAX_PEERS_PER_ENDPOINT;
/// A peer silent this long (simulated) may give its slot to a new one when the table is full [us].
pub const PEER_STALE_US: u64 = 30_000_000;

/// PX4 SITL's forwarding (`mavlink start -f`): whether a CRC-valid `frame` one peer sent
/// goes on to the peers of the other endpoints. It does unless it is addressed to this vehicle
/// (`own_sysid`), cannot be read (a message outside the common dialect) or is a HEARTBEAT:
/// STATUSTEXT and other untargeted messages, and those for another system, are forwarded, so a
/// ground station hears a script on the SDK endpoint, and the other way round. HEARTBEATs stay
/// (PX4 with `MAV_HB_FORW_EN` 0): a stock script's `wait_heartbeat()` on an endpoint then always
/// finds the vehicle, never another client's ground-station heartbeat.
pub fn forwards(frame: &[u8], own_sysid: u8) -> bool {
    use mavlink::Message;
    let Some(Ok(raw)) = firmware_core::link::wire::Frames::new(frame).next() else {
        return false;
    };
    match raw.parse() {
        Ok(mavlink::dialects::common::MavMessage::HEARTBEAT(_)) => false,
        Ok(m) => m.target_system_id().is_none_or(|t| t != own_sysid),
        Err(_) => false,
    }
}

/// One UDP endpoint: where it binds and whom it talks to before anyone has spoken.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EndpointConfig {
    /// Short name for logs ("gcs", "sdk").
    pub name: String,
    /// Local address the socket binds.
    pub bind: SocketAddr,
    /// Remote that always receives the vehicle's frames (PX4: 127.0.0.1:14550 / :14540).
    pub default_remote: SocketAddr,
}

/// A datagram, in either direction.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Datagram {
    /// Index of the endpoint (socket) it came in on / goes out of.
    pub endpoint: usize,
    /// Remote address (source when received, destination when sent).
    pub addr: SocketAddr,
    /// The bytes, unparsed.
    pub bytes: Vec<u8>,
}

/// What the simulation loop needs from a transport: non-blocking receive and fire-and-forget send.
pub trait Link {
    /// The next received datagram, if any; `now_us` is the simulated time of the step boundary
    /// (a scripted test link uses it; sockets ignore it).
    fn recv(&mut self, now_us: u64) -> Option<Datagram>;
    /// Queue `bytes` for sending to `addr` from endpoint `endpoint`; never blocks.
    fn send(&mut self, endpoint: usize, addr: SocketAddr, bytes: &[u8]);
    /// What the transport counted (dropped datagrams above all); zeros for one that counts
    /// nothing.
    fn net_stats(&self) -> NetStats {
        NetStats::default()
    }
}

/// One known peer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Peer {
    /// Endpoint it talks to.
    pub endpoint: usize,
    /// Its address.
    pub addr: SocketAddr,
    /// The endpoint's default remote: never evicted.
    pub is_default: bool,
    /// Simulated time it last sent something [us] (0 if never).
    pub last_heard_us: u64,
}

/// The peers that hear the vehicle: each endpoint's default remote plus everyone who sent to it,
/// bounded per endpoint. A peer's index (its slot) is stable while it is in the table; it is the
/// `peer` argument of `Autopilot::handle_datagram`.
#[derive(Clone, Debug)]
pub struct PeerTable {
    slots: Vec<Option<Peer>>,
    per_endpoint: usize,
    refused: u64,
}

impl PeerTable {
    /// A table with the default remote of every endpoint, at most `per_endpoint` peers each.
    pub fn new(endpoints: &[EndpointConfig], per_endpoint: usize) -> Self {
        let per_endpoint = per_endpoint.max(1);
        let mut slots = vec![None; endpoints.len() * per_endpoint];
        for (e, cfg) in endpoints.iter().enumerate() {
            slots[e * per_endpoint] = Some(Peer {
                endpoint: e,
                addr: cfg.default_remote,
                is_default: true,
                last_heard_us: 0,
            });
        }
        Self {
            slots,
            per_endpoint,
            refused: 0,
        }
    }

    /// Index of the peer `(endpoint, addr)`, adding it if new; `None` (counted) if its endpoint's
    /// share is full of peers heard within [`PEER_STALE_US`].
    pub fn note_sender(&mut self, endpoint: usize, addr: SocketAddr, now_us: u64) -> Option<u8> {
        let range = self.range(endpoint)?;
        if let Some(i) = range
            .clone()
            .find(|&i| matches!(self.slots[i], Some(p) if p.addr == addr))
        {
            if let Some(p) = self.slots[i].as_mut() {
                p.last_heard_us = now_us;
            }
            return Self::index(i);
        }
        let free = range.clone().find(|&i| self.slots[i].is_none());
        // Full: the stalest non-default peer gives way if it has been silent long enough.
        let slot = free.or_else(|| {
            range
                .clone()
                .filter_map(|i| self.slots[i].map(|p| (i, p)))
                .filter(|(_, p)| !p.is_default)
                .filter(|(_, p)| now_us.saturating_sub(p.last_heard_us) >= PEER_STALE_US)
                .min_by_key(|(_, p)| p.last_heard_us)
                .map(|(i, _)| i)
        });
        match slot {
            Some(i) => {
                self.slots[i] = Some(Peer {
                    endpoint,
                    addr,
                    is_default: false,
                    last_heard_us: now_us,
                });
                Self::index(i)
            }
            None => {
                self.refused += 1;
                None
            }
        }
    }

    /// Every peer with its index, in index order.
    pub fn peers(&self) -> impl Iterator<Item = (u8, &Peer)> + '_ {
        self.slots
            .iter()
            .enumerate()
            .filter_map(|(i, p)| Some((Self::index(i)?, p.as_ref()?)))
    }

    /// Number of peers.
    pub fn len(&self) -> usize {
        self.slots.iter().flatten().count()
    }

    /// Whether the table is empty (only with no endpoints).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Datagrams refused because an endpoint's share of the table was full.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    fn range(&self, endpoint: usize) -> Option<std::ops::Range<usize>> {
        let start = endpoint.checked_mul(self.per_endpoint)?;
        (start < self.slots.len()).then(|| start..start + self.per_endpoint)
    }

    fn index(slot: usize) -> Option<u8> {
        u8::try_from(slot).ok()
    }
}

/// Counters of the socket side, shared between the tasks and the loop.
#[derive(Debug, Default)]
pub struct NetCounters {
    /// Datagrams received and queued for the loop.
    pub rx_datagrams: AtomicU64,
    /// Datagrams dropped for exceeding [`MAX_DATAGRAM_BYTES`].
    pub rx_oversize: AtomicU64,
    /// Datagrams dropped because the loop's inbound channel was full.
    pub rx_queue_full: AtomicU64,
    /// Datagrams sent.
    pub tx_datagrams: AtomicU64,
    /// Datagrams dropped because an outbound channel was full.
    pub tx_queue_full: AtomicU64,
    /// Datagrams the OS refused to send (no route, buffer full...).
    pub tx_errors: AtomicU64,
}

/// A snapshot of [`NetCounters`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NetStats {
    /// See [`NetCounters::rx_datagrams`].
    pub rx_datagrams: u64,
    /// See [`NetCounters::rx_oversize`].
    pub rx_oversize: u64,
    /// See [`NetCounters::rx_queue_full`].
    pub rx_queue_full: u64,
    /// See [`NetCounters::tx_datagrams`].
    pub tx_datagrams: u64,
    /// See [`NetCounters::tx_queue_full`].
    pub tx_queue_full: u64,
    /// See [`NetCounters::tx_errors`].
    pub tx_errors: u64,
    /// Datagrams the kernel dropped because a socket's receive buffer was full, summed over the
    /// endpoints (Linux: the `drops` column of `/proc/net/udp{,6}`); None where it cannot be read.
    pub rx_socket_drops: Option<u64>,
}

impl NetCounters {
    /// Current values.
    pub fn snapshot(&self) -> NetStats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        NetStats {
            rx_datagrams: get(&self.rx_datagrams),
            rx_oversize: get(&self.rx_oversize),
            rx_queue_full: get(&self.rx_queue_full),
            tx_datagrams: get(&self.tx_datagrams),
            tx_queue_full: get(&self.tx_queue_full),
            tx_errors: get(&self.tx_errors),
            rx_socket_drops: None,
        }
    }
}

fn bump(c: &AtomicU64) {
    c.fetch_add(1, Ordering::Relaxed);
}

/// A tokio runtime on its own thread ("sitl-net") for the socket tasks, so the simulation loop
/// keeps the main thread to itself. Dropping it stops the tasks.
pub struct NetThread {
    handle: tokio::runtime::Handle,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl NetThread {
    /// Start the runtime thread.
    pub fn start() -> io::Result<Self> {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()?;
        let handle = runtime.handle().clone();
        let (shutdown, stop) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("sitl-net".into())
            .spawn(move || {
                runtime.block_on(async {
                    let _ = stop.await;
                });
            })?;
        Ok(Self {
            handle,
            shutdown: Some(shutdown),
            thread: Some(thread),
        })
    }

    /// Handle to spawn tasks on.
    pub fn handle(&self) -> &tokio::runtime::Handle {
        &self.handle
    }
}

impl Drop for NetThread {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// MAVLink message ids of the answers to a client's requests (parameters, commands, missions,
/// files, logs, time sync). Everything else the vehicle sends is its own: HEARTBEAT, the
/// telemetry streams, STATUSTEXT.
const REPLY_MSG_IDS: &[u32] = &[
    4,   // PING
    22,  // PARAM_VALUE
    39,  // MISSION_ITEM
    40,  // MISSION_REQUEST
    44,  // MISSION_COUNT
    47,  // MISSION_ACK
    51,  // MISSION_REQUEST_INT
    73,  // MISSION_ITEM_INT
    77,  // COMMAND_ACK
    110, // FILE_TRANSFER_PROTOCOL
    111, // TIMESYNC
    118, // LOG_ENTRY
    120, // LOG_DATA
    345, // PARAM_ERROR
];

/// Whether a datagram (one frame, as the loop sends them) is a reply to a request; from the
/// frame's message id, read without parsing (MAVLink 2 bytes 7..10, MAVLink 1 byte 5).
pub fn is_reply(bytes: &[u8]) -> bool {
    let id = match bytes {
        [0xFD, _, _, _, _, _, _, a, b, c, ..] => u32::from_le_bytes([*a, *b, *c, 0]),
        [0xFE, _, _, _, _, id, ..] => u32::from(*id),
        _ => return false,
    };
    REPLY_MSG_IDS.contains(&id)
}

/// One destination's waiting datagrams, in order, and how many of them are replies.
#[derive(Debug)]
struct PeerOut {
    addr: SocketAddr,
    frames: VecDeque<Vec<u8>>,
    replies: usize,
}

/// An endpoint's outgoing datagrams: a queue per destination, served in turn (round robin). A
/// destination holds at most `per_peer` replies and `2 * per_peer` datagrams in all, so a flood
/// of requests fills the replies' share (for the flooding clients and for the others, to whom
/// the vehicle also sends every reply) and what no longer fits is dropped and counted, while
/// the vehicle's HEARTBEAT and telemetry always find room. Each destination's datagrams keep
/// their order: a signed frame sent after a newer one would be refused as a replay.
#[derive(Debug)]
pub struct FairQueue {
    peers: Vec<PeerOut>,
    next: usize,
    per_peer: usize,
}

impl FairQueue {
    /// An empty queue holding at most `per_peer` replies per destination.
    pub fn new(per_peer: usize) -> Self {
        Self {
            peers: Vec::new(),
            next: 0,
            per_peer: per_peer.max(1),
        }
    }

    /// Queue `bytes` for `addr`; false when its share is full (the datagram is dropped).
    pub fn push(&mut self, addr: SocketAddr, bytes: Vec<u8>) -> bool {
        let i = match self.peers.iter().position(|p| p.addr == addr) {
            Some(i) => i,
            None => {
                self.peers.push(PeerOut {
                    addr,
                    frames: VecDeque::new(),
                    replies: 0,
                });
                self.peers.len() - 1
            }
        };
        let p = &mut self.peers[i];
        let reply = is_reply(&bytes);
        if (reply && p.replies >= self.per_peer) || p.frames.len() >= 2 * self.per_peer {
            return false;
        }
        p.replies += usize::from(reply);
        p.frames.push_back(bytes);
        true
    }

    /// The next datagram to send: the next destination's oldest.
    pub fn pop(&mut self) -> Option<(SocketAddr, Vec<u8>)> {
        if self.peers.is_empty() {
            return None;
        }
        let i = self.next % self.peers.len();
        let p = &mut self.peers[i];
        let bytes = p.frames.pop_front();
        if let Some(b) = &bytes {
            p.replies -= usize::from(is_reply(b));
        }
        let addr = p.addr;
        if p.frames.is_empty() {
            // An idle destination leaves the rotation; the last one takes its place and turn.
            self.peers.swap_remove(i);
            self.next = i;
        } else {
            self.next = i + 1;
        }
        bytes.map(|b| (addr, b))
    }

    /// Datagrams waiting.
    pub fn len(&self) -> usize {
        self.peers.iter().map(|p| p.frames.len()).sum()
    }

    /// True when nothing waits.
    pub fn is_empty(&self) -> bool {
        self.peers.is_empty()
    }
}

/// The loop's side of an endpoint's [`FairQueue`], and the wake-up of its send task.
#[derive(Debug)]
struct OutQueue {
    queue: Mutex<FairQueue>,
    ready: Notify,
    closed: AtomicBool,
}

/// The real transport: one UDP socket per endpoint, each served by a receive task and a send task
/// on a tokio runtime the caller provides.
pub struct UdpLink {
    local: Vec<SocketAddr>,
    /// Each socket's inode (Linux), to find its line in `/proc/net/udp`.
    inodes: Vec<u64>,
    inbound: mpsc::Receiver<Datagram>,
    outbound: Vec<Arc<OutQueue>>,
    counters: Arc<NetCounters>,
}

impl Drop for UdpLink {
    fn drop(&mut self) {
        for q in &self.outbound {
            q.closed.store(true, Ordering::Relaxed);
            q.ready.notify_one();
        }
    }
}

impl UdpLink {
    /// Bind every endpoint now (so a port in use is an error at start, with its address) and start
    /// its tasks on `runtime`.
    pub fn bind(
        runtime: &tokio::runtime::Handle,
        endpoints: &[EndpointConfig],
    ) -> io::Result<Self> {
        let counters = Arc::new(NetCounters::default());
        let (in_tx, inbound) = mpsc::channel(CHANNEL_CAPACITY);
        let mut local = Vec::new();
        let mut inodes = Vec::new();
        let mut outbound = Vec::new();
        let _entered = runtime.enter();
        for (e, cfg) in endpoints.iter().enumerate() {
            let std_socket = std::net::UdpSocket::bind(cfg.bind).map_err(|err| {
                let hint = if err.kind() == io::ErrorKind::AddrInUse {
                    "; another SITL runs on these ports? start this one with --instance 1 \
                     (ports +1, system id 2), or give --gcs-bind/--sdk-bind"
                } else {
                    ""
                };
                io::Error::new(
                    err.kind(),
                    format!(
                        "{} endpoint: cannot bind {}: {err}{hint}",
                        cfg.name, cfg.bind
                    ),
                )
            })?;
            std_socket.set_nonblocking(true)?;
            if let Err(e) =
                socket2::SockRef::from(&std_socket).set_recv_buffer_size(RECV_BUFFER_BYTES)
            {
                tracing::debug!(
                    "{} endpoint: receive buffer stays at the default: {e}",
                    cfg.name
                );
            }
            local.push(std_socket.local_addr()?);
            inodes.extend(socket_inode(&std_socket));
            let socket = Arc::new(tokio::net::UdpSocket::from_std(std_socket)?);
            let out = Arc::new(OutQueue {
                queue: Mutex::new(FairQueue::new(OUT_QUEUE_PER_PEER)),
                ready: Notify::new(),
                closed: AtomicBool::new(false),
            });
            outbound.push(out.clone());
            runtime.spawn(receive_task(
                e,
                socket.clone(),
                in_tx.clone(),
                counters.clone(),
            ));
            runtime.spawn(send_task(socket, out, counters.clone()));
        }
        Ok(Self {
            local,
            inodes,
            inbound,
            outbound,
            counters,
        })
    }

    /// The address each endpoint actually bound (port 0 resolved), in endpoint order.
    pub fn local_addrs(&self) -> &[SocketAddr] {
        &self.local
    }

    /// The socket side's counters, with the kernel's receive-buffer drops.
    pub fn stats(&self) -> NetStats {
        NetStats {
            rx_socket_drops: self.socket_drops(),
            ..self.counters.snapshot()
        }
    }

    /// Datagrams the kernel dropped at these sockets' full receive buffers (None: not Linux, or
    /// `/proc` unreadable).
    fn socket_drops(&self) -> Option<u64> {
        if self.inodes.len() != self.local.len() {
            return None;
        }
        let mut total = 0;
        let mut found = 0;
        for table in ["/proc/net/udp", "/proc/net/udp6"] {
            let Ok(text) = std::fs::read_to_string(table) else {
                continue;
            };
            for (inode, drops) in text.lines().skip(1).filter_map(proc_udp_line) {
                if self.inodes.contains(&inode) {
                    total += drops;
                    found += 1;
                }
            }
        }
        (found == self.inodes.len()).then_some(total)
    }
}

/// The inode of a socket (`/proc/self/fd/N` links to `socket:[inode]`), Linux only.
fn socket_inode(socket: &std::net::UdpSocket) -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let link = std::fs::read_link(format!("/proc/self/fd/{}", socket.as_raw_fd())).ok()?;
        let s = link.to_str()?;
        s.strip_prefix("socket:[")?.strip_suffix(']')?.parse().ok()
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = socket;
        None
    }
}

/// (inode, drops) of a `/proc/net/udp` line: inode is the 10th field, drops the last.
fn proc_udp_line(line: &str) -> Option<(u64, u64)> {
    let f: Vec<&str> = line.split_whitespace().collect();
    if f.len() < 13 {
        return None;
    }
    Some((f[9].parse().ok()?, f.last()?.parse().ok()?))
}

impl Link for UdpLink {
    fn recv(&mut self, _now_us: u64) -> Option<Datagram> {
        self.inbound.try_recv().ok()
    }

    fn send(&mut self, endpoint: usize, addr: SocketAddr, bytes: &[u8]) {
        let Some(out) = self.outbound.get(endpoint) else {
            return;
        };
        let queued = match out.queue.lock() {
            Ok(mut q) => q.push(addr, bytes.to_vec()),
            Err(_) => false,
        };
        if queued {
            out.ready.notify_one();
        } else {
            bump(&self.counters.tx_queue_full);
        }
    }

    fn net_stats(&self) -> NetStats {
        self.stats()
    }
}

async fn receive_task(
    endpoint: usize,
    socket: Arc<tokio::net::UdpSocket>,
    to_loop: mpsc::Sender<Datagram>,
    counters: Arc<NetCounters>,
) {
    // One byte more than the cap tells an oversize datagram from one exactly at the cap.
    let mut buf = vec![0u8; MAX_DATAGRAM_BYTES + 1];
    loop {
        let (n, addr) = match socket.recv_from(&mut buf).await {
            Ok(r) => r,
            // ICMP "port unreachable" from a remote nobody listens on surfaces here on some
            // systems; it says nothing about the next datagram. The pause keeps an error that
            // repeats from spinning a core.
            Err(_) => {
                tokio::time::sleep(std::time::Duration::from_millis(1)).await;
                continue;
            }
        };
        if n > MAX_DATAGRAM_BYTES {
            bump(&counters.rx_oversize);
            continue;
        }
        let datagram = Datagram {
            endpoint,
            addr,
            bytes: buf[..n].to_vec(),
        };
        match to_loop.try_send(datagram) {
            Ok(()) => bump(&counters.rx_datagrams),
            Err(mpsc::error::TrySendError::Full(_)) => bump(&counters.rx_queue_full),
            Err(mpsc::error::TrySendError::Closed(_)) => return,
        }
    }
}

/// Datagrams a send task sends before it lets the other tasks of the runtime run.
const SENDS_PER_YIELD: u32 = 16;

async fn send_task(
    socket: Arc<tokio::net::UdpSocket>,
    from_loop: Arc<OutQueue>,
    counters: Arc<NetCounters>,
) {
    let mut sent: u32 = 0;
    loop {
        let next = match from_loop.queue.lock() {
            Ok(mut q) => q.pop(),
            Err(_) => return,
        };
        match next {
            Some((addr, bytes)) => {
                match socket.send_to(&bytes, addr).await {
                    Ok(_) => bump(&counters.tx_datagrams),
                    Err(_) => bump(&counters.tx_errors),
                }
                // A UDP send is ready at once: without a yield now and then a long queue would
                // keep the runtime's one thread from the receive tasks.
                sent = sent.wrapping_add(1);
                if sent.is_multiple_of(SENDS_PER_YIELD) {
                    tokio::task::yield_now().await;
                }
            }
            None if from_loop.closed.load(Ordering::Relaxed) => return,
            // A permit stored by a push between the pop and here wakes it at once.
            None => from_loop.ready.notified().await,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(s: &str) -> SocketAddr {
        s.parse().unwrap()
    }

    fn endpoints() -> Vec<EndpointConfig> {
        vec![
            EndpointConfig {
                name: "gcs".into(),
                bind: addr("127.0.0.1:0"),
                default_remote: addr("127.0.0.1:14550"),
            },
            EndpointConfig {
                name: "sdk".into(),
                bind: addr("127.0.0.1:0"),
                default_remote: addr("127.0.0.1:14540"),
            },
        ]
    }

    fn frame(msgid: u32) -> Vec<u8> {
        let id = msgid.to_le_bytes();
        vec![0xFD, 0, 0, 0, 0, 1, 1, id[0], id[1], id[2], 0, 0]
    }

    #[test]
    fn test_fair_queue_flooded_peer_keeps_heartbeats_and_others_their_turn() {
        // GIVEN a queue whose reply share is full for the flooding client and the quiet one
        let (flooder, quiet) = (addr("127.0.0.1:40001"), addr("127.0.0.1:40002"));
        let mut q = FairQueue::new(4);
        for _ in 0..10 {
            q.push(flooder, frame(77));
            q.push(quiet, frame(77));
        }
        assert_eq!(q.len(), 8);
        assert!(!q.push(quiet, frame(22)), "reply share full");
        // WHEN the vehicle's heartbeat and telemetry come after the flood of COMMAND_ACKs
        for id in [0, 30, 0, 30] {
            assert!(q.push(flooder, frame(id)));
            assert!(q.push(quiet, frame(id)));
        }
        // THEN they are queued, behind the replies in the order they came (signed frames must
        // keep their timestamps' order), and the two peers are served in turn
        let order: Vec<_> = std::iter::from_fn(|| q.pop())
            .map(|(a, b)| (a == quiet, b[7]))
            .collect();
        assert_eq!(order.len(), 16);
        assert!(order.windows(2).all(|w| w[0].0 != w[1].0), "{order:?}");
        for peer in [false, true] {
            let ids: Vec<u8> = order.iter().filter(|o| o.0 == peer).map(|o| o.1).collect();
            assert_eq!(ids, [77, 77, 77, 77, 0, 30, 0, 30]);
        }
        assert!(q.is_empty());
        // AND the share is for replies: own messages fill up to twice it
        for _ in 0..8 {
            assert!(q.push(quiet, frame(0)));
        }
        assert!(!q.push(quiet, frame(0)));
    }

    #[test]
    fn test_is_reply_reads_the_message_id() {
        assert!(is_reply(&frame(22)) && is_reply(&frame(345)) && is_reply(&frame(77)));
        assert!(!is_reply(&frame(0)) && !is_reply(&frame(30)) && !is_reply(&frame(253)));
        assert!(is_reply(&[0xFE, 9, 0, 1, 1, 22, 0, 0]));
        assert!(!is_reply(&[0xFD, 1]) && !is_reply(&[]));
    }

    #[test]
    fn test_forwards_untargeted_and_foreign_frames_only() {
        use firmware_core::link::wire::encode_frame;
        use mavlink::dialects::common::*;
        let text = MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity: MavSeverity::MAV_SEVERITY_INFO,
            text: "hello".into(),
            ..Default::default()
        });
        let cmd = |target_system| {
            MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                target_system,
                target_component: 1,
                command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
                ..Default::default()
            })
        };
        let f = |m: &MavMessage| encode_frame(m, 245, 190, 0).raw_bytes().to_vec();
        assert!(forwards(&f(&text), 1));
        assert!(!forwards(&f(&cmd(1)), 1), "for this vehicle");
        assert!(forwards(&f(&cmd(0)), 1), "broadcast");
        assert!(forwards(&f(&cmd(7)), 1), "another system");
        assert!(!forwards(b"garbage", 1));
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            ..Default::default()
        });
        assert!(!forwards(&f(&hb), 1), "a ground station's heartbeat stays");
    }

    #[test]
    fn test_new_table_has_default_remotes() {
        let t = PeerTable::new(&endpoints(), 4);
        let peers: Vec<_> = t.peers().map(|(i, p)| (i, p.endpoint, p.addr)).collect();
        assert_eq!(
            peers,
            vec![
                (0, 0, addr("127.0.0.1:14550")),
                (4, 1, addr("127.0.0.1:14540"))
            ]
        );
    }

    #[test]
    fn test_default_remote_sending_keeps_its_index() {
        let mut t = PeerTable::new(&endpoints(), 4);
        assert_eq!(t.note_sender(0, addr("127.0.0.1:14550"), 10), Some(0));
        assert_eq!(t.note_sender(1, addr("127.0.0.1:14540"), 10), Some(4));
        assert_eq!(t.len(), 2);
    }

    #[test]
    fn test_new_senders_get_stable_indices_per_endpoint() {
        let mut t = PeerTable::new(&endpoints(), 4);
        let a = t.note_sender(0, addr("127.0.0.1:40001"), 1);
        let b = t.note_sender(0, addr("127.0.0.1:40002"), 2);
        // The same address on the other endpoint is a different peer.
        let c = t.note_sender(1, addr("127.0.0.1:40001"), 3);
        assert_eq!((a, b, c), (Some(1), Some(2), Some(5)));
        assert_eq!(t.note_sender(0, addr("127.0.0.1:40001"), 4), Some(1));
        assert_eq!(t.len(), 5);
    }

    #[test]
    fn test_full_table_refuses_fresh_peers_and_recycles_stale_ones() {
        let mut t = PeerTable::new(&endpoints(), 3);
        assert_eq!(t.note_sender(0, addr("10.0.0.1:1"), 100), Some(1));
        assert_eq!(t.note_sender(0, addr("10.0.0.2:1"), 200), Some(2));
        // Full, everyone heard recently: refused and counted.
        assert_eq!(t.note_sender(0, addr("10.0.0.3:1"), 300), None);
        assert_eq!(t.refused(), 1);
        // Later the first one has gone quiet: the newcomer takes its slot, never the default's.
        let later = 100 + PEER_STALE_US;
        assert_eq!(t.note_sender(0, addr("10.0.0.3:1"), later), Some(1));
        assert!(t.peers().any(|(i, p)| i == 0 && p.is_default));
        assert!(!t.peers().any(|(_, p)| p.addr == addr("10.0.0.1:1")));
    }

    #[test]
    fn test_unknown_endpoint_is_refused() {
        let mut t = PeerTable::new(&endpoints(), 2);
        assert_eq!(t.note_sender(7, addr("10.0.0.1:1"), 0), None);
    }

    #[test]
    fn test_udp_link_moves_datagrams_both_ways() {
        let net = NetThread::start().unwrap();
        let mut link = UdpLink::bind(net.handle(), &endpoints()).unwrap();
        let vehicle = link.local_addrs()[1];
        let client = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        client
            .set_read_timeout(Some(std::time::Duration::from_secs(5)))
            .unwrap();
        client.send_to(b"hello", vehicle).unwrap();
        // Oversize: dropped and counted, not delivered.
        client
            .send_to(&vec![0u8; MAX_DATAGRAM_BYTES + 1], vehicle)
            .unwrap();
        client.send_to(b"again", vehicle).unwrap();
        let mut got = Vec::new();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
        while got.len() < 2 && std::time::Instant::now() < deadline {
            match link.recv(0) {
                Some(d) => got.push(d),
                None => std::thread::sleep(std::time::Duration::from_millis(1)),
            }
        }
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].endpoint, 1);
        assert_eq!(got[0].addr, client.local_addr().unwrap());
        assert_eq!(got[0].bytes, b"hello");
        assert_eq!(got[1].bytes, b"again");
        assert_eq!(link.stats().rx_oversize, 1);
        link.send(1, client.local_addr().unwrap(), b"reply");
        let mut buf = [0u8; 64];
        let (n, from) = client.recv_from(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"reply");
        assert_eq!(from, vehicle);
    }

    #[test]
    fn test_proc_udp_line_reads_inode_and_drops() {
        let line = "  123: 0100007F:4952 00000000:0000 07 00000000:00000000 00:00000000 \
                    00000000  1000        0 4242 2 0000000000000000 17";
        assert_eq!(proc_udp_line(line), Some((4242, 17)));
        assert_eq!(proc_udp_line("  sl  local_address rem_address"), None);
    }

    #[test]
    fn test_every_datagram_sent_is_delivered_or_counted_where_dropped() {
        // GIVEN a link whose loop side reads nothing for a while
        let net = NetThread::start().unwrap();
        let mut link = UdpLink::bind(net.handle(), &endpoints()[..1]).unwrap();
        let vehicle = link.local_addrs()[0];
        let client = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        // WHEN more datagrams arrive than the channel holds (and some oversize ones)
        let sent = CHANNEL_CAPACITY as u64 + 3000;
        for i in 0..sent {
            let len = if i % 1000 == 0 {
                MAX_DATAGRAM_BYTES + 1
            } else {
                40
            };
            client.send_to(&vec![i as u8; len], vehicle).unwrap();
            // Paced, so that most reach the socket task rather than the kernel's drop count.
            if i % 50 == 49 {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        // ... and the socket task has had time to take what the kernel kept
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
        let settled = |s: &NetStats| {
            s.rx_datagrams + s.rx_oversize + s.rx_queue_full + s.rx_socket_drops.unwrap_or(0)
        };
        while settled(&link.stats()) < sent && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let st = link.stats();
        // THEN the channel was full, and every datagram is accounted for: delivered, oversize,
        // dropped at the full channel, or dropped by the kernel at the full socket buffer
        assert!(
            st.rx_queue_full + st.rx_socket_drops.unwrap_or(0) > 0,
            "{st:?}"
        );
        assert_eq!(st.rx_datagrams, CHANNEL_CAPACITY as u64, "{st:?}");
        assert!(st.rx_oversize <= sent.div_ceil(1000), "{st:?}");
        if cfg!(target_os = "linux") {
            assert!(st.rx_socket_drops.is_some(), "{st:?}");
            assert_eq!(settled(&st), sent, "{st:?}");
        }
        let mut delivered = 0;
        while link.recv(0).is_some() {
            delivered += 1;
        }
        assert_eq!(delivered, CHANNEL_CAPACITY);
    }
}
