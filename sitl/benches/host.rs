//! Host loop costs: one simulated second of `sitl run`'s loop (plant + autopilot + logs, no
//! sockets), floating disarmed and hovering armed; splitting a received datagram into frames for the tlog, and the peer lookup done for
//! every datagram. Run with `cargo bench -p sitl --bench host`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use firmware_core::autopilot::{Autopilot, BootConfig};
use mavlink::dialects::common as mav;
use sitl::net::{Datagram, EndpointConfig, Link, PeerTable, MAX_PEERS_PER_ENDPOINT};
use sitl::plant::{Plant, VehicleParams};
use sitl::sim::runner::Runner;
use sitl::sim::state_csv::StateCsv;
use sitl::sim::vehicle::{floating_at_home, Vehicle};
use sitl::tlog::{self, TlogWriter};
use std::net::SocketAddr;

/// No sockets: sends are dropped; `inbox` is delivered at the first step boundaries.
struct NullLink {
    inbox: Vec<Datagram>,
}
impl Link for NullLink {
    fn recv(&mut self, _now_us: u64) -> Option<Datagram> {
        self.inbox.pop()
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

fn command(command: mav::MavCmd, p1: f32, p2: f32, p7: f32) -> Vec<u8> {
    let mut out = Vec::new();
    let header = mavlink::MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    let msg = mav::MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
        param1: p1,
        param2: p2,
        param3: 0.0,
        param4: f32::NAN,
        param5: f32::NAN,
        param6: f32::NAN,
        param7: p7,
        command,
        target_system: 1,
        target_component: 1,
        confirmation: 0,
    });
    mavlink::write_v2_msg(&mut out, header, &msg).unwrap();
    out
}

fn runner(inbox: Vec<Vec<u8>>) -> Runner<NullLink, std::io::Sink> {
    let params = VehicleParams::chen2019();
    let plant = Plant::new(params.clone(), floating_at_home(&params));
    let autopilot = Autopilot::new(BootConfig::new(1, 38.867, 121.531, 0.0));
    Runner::new(
        Vehicle::new(plant, autopilot).unwrap(),
        NullLink {
            inbox: inbox
                .into_iter()
                .rev()
                .map(|bytes| Datagram {
                    endpoint: 0,
                    addr: "127.0.0.1:14550".parse().unwrap(),
                    bytes,
                })
                .collect(),
        },
        PeerTable::new(&endpoints(), MAX_PEERS_PER_ENDPOINT),
        TlogWriter::new(std::io::sink()),
        StateCsv::new(std::io::sink()).unwrap(),
        None,
        0,
        20,
    )
}

fn bench_loop(c: &mut Criterion) {
    let mut r = runner(Vec::new());
    c.bench_function("host_loop_1s_simulated_disarmed", |b| {
        b.iter(|| {
            for _ in 0..1000 {
                r.step();
            }
        })
    });
    // Forced arm, take off to 2 m, settle 10 s: then hovering in air with telemetry streaming.
    let mut r = runner(vec![
        command(mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 21196.0, 0.0),
        command(mav::MavCmd::MAV_CMD_NAV_TAKEOFF, f32::NAN, 0.0, 2.0),
    ]);
    for _ in 0..10_000 {
        r.step();
    }
    assert!(
        r.vehicle().autopilot().is_armed(),
        "bench vehicle did not arm"
    );
    c.bench_function("host_loop_1s_simulated_hover", |b| {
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
