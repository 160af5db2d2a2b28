//! Host loop costs: one simulated second of `sitl run`'s loop (plant + autopilot + logs, no
//! sockets), splitting a received datagram into frames for the tlog, and the peer lookup done for
//! every datagram. Run with `cargo bench -p sitl --bench host`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use firmware_core::autopilot::{Autopilot, BootConfig};
use sitl::net::{Datagram, EndpointConfig, Link, PeerTable, MAX_PEERS_PER_ENDPOINT};
use sitl::plant::{Plant, VehicleParams};
use sitl::sim::runner::Runner;
use sitl::sim::state_csv::StateCsv;
use sitl::sim::vehicle::{floating_at_home, Vehicle};
use sitl::tlog::{self, TlogWriter};
use std::net::SocketAddr;

/// No sockets: nothing arrives, sends are dropped.
struct NullLink;
impl Link for NullLink {
    fn recv(&mut self, _now_us: u64) -> Option<Datagram> {
        None
    }
    fn send(&mut self, _endpoint: usize, _addr: SocketAddr, bytes: &[u8]) {
        black_box(bytes);
    }
}

fn endpoints() -> Vec<EndpointConfig> {
    let a = |s: &str| s.parse::<SocketAddr>().unwrap();
    ["gcs", "sdk"]
        .iter()
        .zip([a("127.0.0.1:14550"), a("127.0.0.1:14540")])
        .map(|(name, remote)| EndpointConfig {
            name: name.to_string(),
            bind: a("127.0.0.1:0"),
            default_remote: remote,
        })
        .collect()
}

fn runner() -> Runner<NullLink, std::io::Sink> {
    let params = VehicleParams::chen2019();
    let plant = Plant::new(params.clone(), floating_at_home(&params));
    let autopilot = Autopilot::new(BootConfig::new(1, 38.867, 121.531, 0.0));
    Runner::new(
        Vehicle::new(plant, autopilot).unwrap(),
        NullLink,
        PeerTable::new(&endpoints(), MAX_PEERS_PER_ENDPOINT),
        TlogWriter::new(std::io::sink()),
        StateCsv::new(std::io::sink()).unwrap(),
        None,
        0,
        20,
    )
}

fn bench_loop(c: &mut Criterion) {
    let mut r = runner();
    c.bench_function("host_loop_1s_simulated_disarmed", |b| {
        b.iter(|| {
            for _ in 0..1000 {
                r.step();
            }
        })
    });
}

fn bench_frames(c: &mut Criterion) {
    let mut datagram = Vec::new();
    let header = mavlink::MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    let msg = mavlink::dialects::common::MavMessage::HEARTBEAT(Default::default());
    for _ in 0..4 {
        mavlink::write_v2_msg(&mut datagram, header, &msg).unwrap();
    }
    datagram.extend_from_slice(&[0x55; 40]);
    c.bench_function("tlog_valid_frames_4_frames_plus_junk", |b| {
        b.iter(|| tlog::valid_frames(black_box(&datagram)))
    });
}

fn bench_peers(c: &mut Criterion) {
    let mut t = PeerTable::new(&endpoints(), MAX_PEERS_PER_ENDPOINT);
    let addrs: Vec<SocketAddr> = (0..15)
        .map(|i| SocketAddr::from(([127, 0, 0, 1], 40000 + i)))
        .collect();
    for a in &addrs {
        t.note_sender(0, *a, 0);
    }
    let last = addrs[14];
    c.bench_function("peer_table_lookup_full_endpoint", |b| {
        b.iter(|| t.note_sender(0, black_box(last), 1))
    });
}

criterion_group!(benches, bench_loop, bench_frames, bench_peers);
criterion_main!(benches);
