//! The live view (`sitl run --view`) against the real binary over real TCP: the page and its
//! embedded assets answer, the stream carries the documented schema (docs/view.md), stalled and
//! hostile clients (never reading, too many, junk, oversized) neither stall the loop nor change
//! what it computes: the state CSV of a run with the view and its clients is the one of a
//! `--speedup inf` run without, byte for byte. The in-process test with a scripted flight and a server that takes
//! every snapshot is `sim::runner::tests::test_the_live_view_changes_nothing_computed`.

mod host_support;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use mavlink::dialects::common as mav;

const TIMEOUT: Duration = Duration::from_secs(120);

struct Run {
    child: Child,
    lines: mpsc::Receiver<String>,
    seen: Vec<String>,
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .into()
}

fn spawn(dir: &Path, extra: &[&str]) -> Run {
    let mut args = vec![
        "run".to_string(),
        "--data-dir".into(),
        dir.display().to_string(),
        "--log-dir".into(),
        dir.join("logs").display().to_string(),
    ];
    // Remotes nobody listens on (never QGroundControl's 14550 on the test machine).
    for a in [
        "--gcs-bind",
        "127.0.0.1:0",
        "--sdk-bind",
        "127.0.0.1:0",
        "--gcs-remote",
        "127.0.0.1:9",
        "--sdk-remote",
        "127.0.0.1:9",
    ] {
        args.push(a.into());
    }
    args.extend(extra.iter().map(|a| a.to_string()));
    spawn_sitl(&args)
}

/// `sitl ARGS...` from the workspace root, its stdout read line by line.
fn spawn_sitl(args: &[String]) -> Run {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sitl"))
        .args(args)
        .current_dir(workspace_root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn sitl");
    let out = child.stdout.take().unwrap();
    let (tx, lines) = mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    Run {
        child,
        lines,
        seen: Vec::new(),
    }
}

impl Run {
    /// The rest of the first stdout line that starts with `sitl: <prefix>`.
    fn line(&mut self, prefix: &str) -> String {
        let p = format!("sitl: {prefix}");
        if let Some(l) = self.seen.iter().find(|l| l.starts_with(&p)) {
            return l[p.len()..].to_string();
        }
        let deadline = Instant::now() + TIMEOUT;
        while Instant::now() < deadline {
            match self.lines.recv_timeout(Duration::from_millis(100)) {
                Ok(l) => {
                    self.seen.push(l.clone());
                    if let Some(rest) = l.strip_prefix(&p) {
                        return rest.to_string();
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        panic!("no line {p:?} in {:?}", self.seen);
    }

    fn view_addr(&mut self) -> SocketAddr {
        let url = self.line("view http://");
        url.trim_end_matches('/').parse().unwrap()
    }

    /// Wait for the exit (`--duration`), with every stdout line.
    fn wait(mut self) -> Vec<String> {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                assert!(s.success(), "sitl failed: {:?}", self.seen);
                break;
            }
            assert!(Instant::now() < deadline, "sitl did not finish");
            std::thread::sleep(Duration::from_millis(20));
        }
        while let Ok(l) = self.lines.recv_timeout(Duration::from_millis(500)) {
            self.seen.push(l);
        }
        std::mem::take(&mut self.seen)
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A plain HTTP/1.1 GET: status, headers, body.
fn get(addr: SocketAddr, path: &str) -> (u16, String, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut all = Vec::new();
    s.read_to_end(&mut all).unwrap();
    let split = all.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&all[..split]).to_string();
    let status = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    (status, head.to_lowercase(), all[split + 4..].to_vec())
}

/// A WebSocket client written out (RFC 6455), to hold the server to the protocol and to misbehave.
struct Ws {
    s: TcpStream,
    buf: Vec<u8>,
}

impl Ws {
    /// Connect and upgrade; Err(status) when the server refuses.
    fn connect(addr: SocketAddr) -> Result<Ws, u16> {
        let mut s = TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        write!(
            s,
            "GET /ws HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
        )
        .unwrap();
        let mut buf = Vec::new();
        let mut chunk = [0u8; 4096];
        let split = loop {
            if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
                break i;
            }
            let n = s.read(&mut chunk).unwrap();
            assert!(n > 0, "closed during the handshake");
            buf.extend_from_slice(&chunk[..n]);
        };
        let head = String::from_utf8_lossy(&buf[..split]).to_string();
        let status: u16 = head.split_whitespace().nth(1).unwrap().parse().unwrap();
        if status != 101 {
            return Err(status);
        }
        let buf = buf[split + 4..].to_vec();
        Ok(Ws { s, buf })
    }

    /// The next text message (server frames are unmasked); None when the server closed.
    fn text(&mut self) -> Option<String> {
        loop {
            if let Some((op, payload, used)) = parse_frame(&self.buf) {
                self.buf.drain(..used);
                match op {
                    1 => return Some(String::from_utf8(payload).unwrap()),
                    8 => return None,
                    _ => continue,
                }
            }
            let mut chunk = [0u8; 65536];
            match self.s.read(&mut chunk) {
                Ok(0) | Err(_) => return None,
                Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
            }
        }
    }

    /// Send one masked frame (opcode 1 text, 2 binary).
    fn send(&mut self, op: u8, payload: &[u8]) -> std::io::Result<()> {
        let mut f = vec![0x80 | op];
        match payload.len() {
            n if n < 126 => f.push(0x80 | n as u8),
            n if n < 65536 => {
                f.push(0x80 | 126);
                f.extend_from_slice(&(n as u16).to_be_bytes());
            }
            n => {
                f.push(0x80 | 127);
                f.extend_from_slice(&(n as u64).to_be_bytes());
            }
        }
        let mask = [0x12, 0x34, 0x56, 0x78];
        f.extend_from_slice(&mask);
        f.extend(payload.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
        self.s.write_all(&f)
    }
}

fn parse_frame(b: &[u8]) -> Option<(u8, Vec<u8>, usize)> {
    if b.len() < 2 {
        return None;
    }
    let op = b[0] & 0x0F;
    let (len, mut at) = match b[1] & 0x7F {
        126 if b.len() >= 4 => (u16::from_be_bytes([b[2], b[3]]) as usize, 4),
        127 if b.len() >= 10 => (
            u64::from_be_bytes(b[2..10].try_into().unwrap()) as usize,
            10,
        ),
        126 | 127 => return None,
        n => (n as usize, 2),
    };
    let masked = b[1] & 0x80 != 0;
    let mask = if masked {
        let m = b.get(at..at + 4)?.to_vec();
        at += 4;
        Some(m)
    } else {
        None
    };
    let data = b.get(at..at + len)?;
    let payload = match mask {
        Some(m) => data.iter().enumerate().map(|(i, x)| x ^ m[i % 4]).collect(),
        None => data.to_vec(),
    };
    Some((op, payload, at + len))
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

#[test]
fn test_page_and_assets_answer_and_the_stream_carries_the_schema() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = spawn(dir.path(), &["--speedup", "2", "--view", "127.0.0.1:0"]);
    let addr = run.view_addr();
    // The page, which loads the embedded libraries through an import map.
    let (status, head, body) = get(addr, "/");
    assert_eq!(status, 200);
    assert!(head.contains("content-type: text/html"), "{head}");
    let page = String::from_utf8(body).unwrap();
    assert!(page.contains("importmap") && page.contains("/assets/view.js"));
    for (asset, what) in [
        ("view.js", "WebSocket"),
        ("view.css", "#scene"),
        ("three.module.min.js", "WebGLRenderer"),
        ("three.core.min.js", "Copyright 2010-2025 Three.js Authors"),
        ("OrbitControls.js", "class OrbitControls"),
        ("three-LICENSE.txt", "MIT"),
    ] {
        let (status, head, body) = get(addr, &format!("/assets/{asset}"));
        assert_eq!(status, 200, "{asset}");
        assert!(!head.contains("content-type: text/html"), "{asset}: {head}");
        assert!(
            String::from_utf8_lossy(&body).contains(what),
            "{asset} lacks {what:?}"
        );
    }
    for missing in [
        "/assets/nothing.js",
        "/assets/..%2FCargo.toml",
        "/etc/passwd",
    ] {
        assert_eq!(get(addr, missing).0, 404, "{missing}");
    }

    // The stream: hello first, then state updates, every message versioned.
    let mut ws = Ws::connect(addr).unwrap();
    let hello = json(&ws.text().unwrap());
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["v"], 1);
    assert_eq!(hello["source"], "live");
    assert_eq!(hello["scene"]["layer_eps_m"], 0.25);
    assert_eq!(hello["scene"]["surface"]["kind"], "flat");
    assert!(hello["scene"]["waypoints_m"].is_array());
    let mut last_t = -1.0;
    let mut track_points = 0;
    for _ in 0..10 {
        let m = json(&ws.text().unwrap());
        assert_eq!(m["type"], "state", "{m}");
        assert_eq!(m["v"], 1);
        let s = &m["state"];
        let t = s["t_s"].as_f64().unwrap();
        assert!(t > last_t, "time went from {last_t} to {t}");
        last_t = t;
        for (field, n) in [
            ("pos_m", 3),
            ("vel_m_s", 3),
            ("q", 4),
            ("euler_rad", 3),
            ("omega_rad_s", 4),
            ("omega_cmd_rad_s", 4),
        ] {
            assert_eq!(s[field].as_array().map(Vec::len), Some(n), "{field}: {s}");
        }
        // Floating at home, disarmed, in the air mode (the CG just under the surface).
        assert_eq!(s["medium"], "AIR");
        assert_eq!(s["medium_num"], 0);
        assert_eq!(s["armed"], false);
        assert!(s["pos_m"][2].as_f64().unwrap().abs() < 0.3, "{s}");
        assert!(s["ks"].as_f64().unwrap() > 0.0 && s["ks"].as_f64().unwrap() < 1.0);
        assert_eq!(s["link"]["signing"], false);
        assert!(s["link"]["peers_heard"].is_u64());
        assert!(s["flight_mode"].is_string());
        for p in m["track"].as_array().unwrap() {
            assert_eq!(p.as_array().unwrap().len(), 5, "{p}");
            track_points += 1;
        }
        assert!(m["texts"].is_array() && m["skipped"].is_u64());
    }
    assert!(track_points > 0);
}

#[test]
fn test_stalled_and_hostile_clients_neither_stall_the_loop_nor_change_the_trajectory() {
    let args = ["--speedup", "inf", "--duration", "400"];
    // Without the view.
    let plain_dir = tempfile::tempdir().unwrap();
    let mut plain = spawn(plain_dir.path(), &args);
    let plain_csv = PathBuf::from(plain.line("csv "));
    plain.wait();

    // With the view and bad clients connected while the loop runs.
    let dir = tempfile::tempdir().unwrap();
    // Paced at 40x so that the clients below meet a running loop (pacing changes only how long
    // the loop sleeps: sim::runner::tests::test_pacing_does_not_change_what_is_computed).
    let with = [
        "--speedup",
        "40",
        "--duration",
        "400",
        "--view",
        "127.0.0.1:0",
    ];
    let mut run = spawn(dir.path(), &with);
    let addr = run.view_addr();
    let csv = PathBuf::from(run.line("csv "));
    // A client that never reads (its receive buffer as small as the kernel allows).
    let stalled = {
        let sock =
            socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
        sock.set_recv_buffer_size(1).unwrap();
        sock.connect(&addr.into()).unwrap();
        let mut s: TcpStream = sock.into();
        write!(
            s,
            "GET /ws HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
        )
        .unwrap();
        s
    };
    // An oversized message closes its sender.
    let mut big = Ws::connect(addr).unwrap();
    let _hello = big.text().unwrap();
    let _ = big.send(2, &vec![0x55; 64 * 1024]);
    let mut closed = false;
    for _ in 0..1000 {
        if big.text().is_none() {
            closed = true;
            break;
        }
    }
    assert!(closed, "an oversized message did not close its sender");
    // So does a stream of junk.
    let mut chatty = Ws::connect(addr).unwrap();
    let _hello = chatty.text().unwrap();
    for i in 0..200 {
        if chatty.send(1, format!("arm {i}").as_bytes()).is_err() {
            break;
        }
    }
    let mut closed = false;
    for _ in 0..1000 {
        if chatty.text().is_none() {
            closed = true;
            break;
        }
    }
    assert!(closed, "a client sending junk was not closed");
    // Too many viewers at once: the extra ones are refused.
    let mut crowd = Vec::new();
    let mut refused = 0;
    for _ in 0..40 {
        match Ws::connect(addr) {
            Ok(ws) => crowd.push(ws),
            Err(status) => {
                assert_eq!(status, 503);
                refused += 1;
            }
        }
    }
    assert!(refused >= 8, "{refused} refused");
    // The run reaches its duration with all of them still connected and none reading.
    let lines = run.wait();
    drop((stalled, crowd));
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("sitl: stopped (duration reached)")),
        "{lines:?}"
    );
    let a = std::fs::read(workspace_root().join(plain_csv)).unwrap();
    let b = std::fs::read(workspace_root().join(csv)).unwrap();
    assert_eq!(a.len(), b.len(), "state CSVs differ in length");
    assert!(a == b, "state CSVs differ");
    // 400 s at the default 50 rows/s, plus the header.
    assert_eq!(a.iter().filter(|c| **c == b'\n').count(), 20_001);
}

/// A mission item in LOCAL_NED (x north, y east, z down) [m].
fn item(seq: u16, command: mav::MavCmd, ned_m: [f32; 3]) -> mav::MavMessage {
    mav::MavMessage::MISSION_ITEM_INT(mav::MISSION_ITEM_INT_DATA {
        param4: f32::NAN,
        // MISSION_ITEM_INT carries local x, y as metres * 1e4.
        x: (ned_m[0] * 1e4).round() as i32,
        y: (ned_m[1] * 1e4).round() as i32,
        z: ned_m[2],
        seq,
        command,
        target_system: 1,
        target_component: 1,
        frame: mav::MavFrame::MAV_FRAME_LOCAL_NED,
        autocontinue: 1,
        ..Default::default()
    })
}

fn armed(m: &mav::MavMessage) -> Option<bool> {
    match m {
        mav::MavMessage::HEARTBEAT(hb) => Some(
            hb.base_mode
                .contains(mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
        ),
        _ => None,
    }
}

/// Fly a dive with the real binary over real UDP (take off 1 m, a waypoint 2 m north and 1.5 m
/// down, up to the surface: land and disarm); its tlog.
fn fly_a_dive(dir: &Path) -> PathBuf {
    use host_support::{command, Client};
    use mav::MavCmd::*;
    // Up to 25x no telemetry is thinned (docs/mavlink.md, Telemetry): every position is logged.
    let sitl = host_support::start(dir, &["--speedup", "20"]);
    let to = sitl.gcs;
    let mut client = Client::new();
    assert!(client.wait_heartbeat(to, 1).is_some());
    let items = [
        item(0, MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, -1.0]),
        item(1, MAV_CMD_NAV_WAYPOINT, [2.0, 0.0, 1.5]),
        item(2, MAV_CMD_NAV_LAND, [2.0, 0.0, 0.0]),
    ];
    client.send(
        to,
        &mav::MavMessage::MISSION_COUNT(mav::MISSION_COUNT_DATA {
            count: items.len() as u16,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
    );
    loop {
        let (_, _, m) = client
            .wait_for(to, TIMEOUT, |_, h, m| {
                h.system_id == 1
                    && matches!(
                        m,
                        mav::MavMessage::MISSION_REQUEST_INT(_) | mav::MavMessage::MISSION_ACK(_)
                    )
            })
            .expect("the vehicle did not pull the mission");
        match m {
            mav::MavMessage::MISSION_REQUEST_INT(r) => client.send(to, &items[usize::from(r.seq)]),
            mav::MavMessage::MISSION_ACK(a) => {
                assert_eq!(a.mavtype, mav::MavMissionResult::MAV_MISSION_ACCEPTED);
                break;
            }
            _ => unreachable!(),
        }
    }
    // Mode MISSION (PX4 main 4, sub 4), then arm.
    client.send(
        to,
        &command(MAV_CMD_DO_SET_MODE, [1.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0]),
    );
    client.send(
        to,
        &command(
            MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ),
    );
    client
        .wait_for(to, TIMEOUT, |_, h, m| {
            h.system_id == 1 && armed(m) == Some(true)
        })
        .expect("the vehicle did not arm");
    client
        .wait_for(to, TIMEOUT * 3, |_, h, m| {
            h.system_id == 1 && armed(m) == Some(false)
        })
        .expect("the mission did not end disarmed");
    // One more position after the disarming HEARTBEAT, so the log's last state is disarmed.
    client
        .wait_for(to, TIMEOUT, |_, h, m| {
            h.system_id == 1 && matches!(m, mav::MavMessage::LOCAL_POSITION_NED(_))
        })
        .expect("no position after disarming");
    let tlog = sitl.tlog.clone();
    let done = sitl.stop("TERM");
    assert!(done.status.success(), "{done:#?}");
    tlog
}

#[test]
fn test_sitl_view_plays_the_tlog_of_a_dive() {
    // GIVEN the tlog of a flight across the surface
    let dir = tempfile::tempdir().unwrap();
    let tlog = fly_a_dive(dir.path());
    // WHEN `sitl view` serves it
    let mut view = spawn_sitl(&[
        "view".into(),
        tlog.display().to_string(),
        "--view".into(),
        "127.0.0.1:0".into(),
    ]);
    let addr = view.view_addr();
    let mut ws = Ws::connect(addr).unwrap();
    let hello = json(&ws.text().unwrap());
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["source"], "recording");
    let rec = json(&ws.text().unwrap());
    assert_eq!(rec["type"], "recording");
    assert_eq!(rec["v"], 1);
    // THEN the recording is the vehicle's telemetry, in ENU, through the crossing and back
    let frames = rec["frames"].as_array().unwrap();
    let texts = rec["texts"].as_array().unwrap();
    assert!(frames.len() > 100, "{} frames; {texts:?}", frames.len());
    assert_eq!(rec["rows"].as_u64().unwrap() as usize, frames.len());
    let num = |f: &serde_json::Value, k: &str, i: usize| f[k][i].as_f64().unwrap();
    let mut last_t = -1.0;
    for f in frames {
        let t = f["t_s"].as_f64().unwrap();
        assert!(t >= last_t, "time went back from {last_t} to {t}");
        last_t = t;
    }
    let water: Vec<_> = frames.iter().filter(|f| f["medium"] == "WATER").collect();
    assert!(!water.is_empty(), "never in WATER");
    let deepest = water
        .iter()
        .min_by(|a, b| num(a, "pos_m", 2).total_cmp(&num(b, "pos_m", 2)))
        .unwrap();
    // 1.5 m down, 2 m north = ENU y, not east.
    assert!(num(deepest, "pos_m", 2) < -1.0, "{deepest}");
    assert!(num(deepest, "pos_m", 1) > 1.5, "{deepest}");
    assert!(num(deepest, "pos_m", 0).abs() < 0.5, "{deepest}");
    assert_eq!(deepest["medium_num"], 4);
    assert_eq!(deepest["ks"], 1.0);
    assert!(deepest["arm_rad"].as_f64().unwrap() > 3.0, "{deepest}");
    assert_eq!(deepest["armed"], true);
    assert_eq!(deepest["flight_mode"], "MISSION");
    let q = deepest["q"].as_array().unwrap();
    let norm: f64 = q.iter().map(|x| x.as_f64().unwrap().powi(2)).sum();
    assert!((norm - 1.0).abs() < 1e-4, "{q:?}");
    // Rotors turned (ESC_STATUS) and were commanded (SERVO_OUTPUT_RAW) in the air.
    assert!(frames.iter().any(|f| f["medium"] == "AIR"
        && num(f, "omega_rad_s", 0) > 100.0
        && num(f, "omega_cmd_rad_s", 0) > 100.0));
    // The modes in order: in, under, out.
    let modes: Vec<&str> = frames
        .iter()
        .map(|f| f["medium"].as_str().unwrap())
        .collect();
    let at = |m: &str| {
        modes
            .iter()
            .position(|x| *x == m)
            .unwrap_or_else(|| panic!("no {m}"))
    };
    assert!(at("ENTRY_FLIP") < at("WATER") && at("WATER") < at("EXIT_FLIP"));
    assert_eq!(*modes.last().unwrap(), "AIR");
    assert_eq!(frames.last().unwrap()["armed"], false);
    // The vehicle's STATUSTEXTs come along, on the same clock.
    let under = texts
        .iter()
        .find(|t| t["text"] == "underwater")
        .expect("no 'underwater' text");
    let t_under = under["t_s"].as_f64().unwrap();
    let first_water = water[0]["t_s"].as_f64().unwrap();
    assert!(
        (t_under - first_water).abs() < 0.2,
        "{t_under} vs {first_water}"
    );
    drop(view);
}

#[test]
fn test_scenario_view_flies_then_serves_its_playback() {
    // GIVEN `sitl scenario cross-medium --view` on a free port
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut run = spawn_sitl(&[
        "scenario".into(),
        "cross-medium".into(),
        "--out".into(),
        out.display().to_string(),
        "--no-plots".into(),
        "--view".into(),
        "127.0.0.1:0".into(),
    ]);
    // WHEN it has flown (the CSV is complete before the page is served) and serves the page
    let addr = run.view_addr();
    let csv = std::fs::read_to_string(out.join("cross-medium.csv")).unwrap();
    let rows = csv.lines().count() - 1;
    let (status, _, page) = get(addr, "/");
    assert_eq!(status, 200);
    assert!(String::from_utf8_lossy(&page).contains("/assets/view.js"));
    // THEN the stream's first message is the hello of a recording, then the whole playback
    let mut ws = Ws::connect(addr).unwrap();
    let hello = json(&ws.text().unwrap());
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["v"], 1);
    assert_eq!(hello["source"], "recording");
    assert!(
        hello["name"]
            .as_str()
            .unwrap()
            .ends_with("cross-medium.csv"),
        "{}",
        hello["name"]
    );
    assert_eq!(hello["state"]["t_s"], 0.0);
    let rec = json(&ws.text().unwrap());
    assert_eq!(rec["type"], "recording");
    assert_eq!(rec["rows"].as_u64().unwrap() as usize, rows);
    let frames = rec["frames"].as_array().unwrap();
    assert!(!frames.is_empty() && frames.len() <= rows);
    assert!(
        frames.iter().any(|f| f["medium"] == "WATER"),
        "never in WATER"
    );
    let last = frames.last().unwrap()["t_s"].as_f64().unwrap();
    assert!((last - 36.0).abs() < 0.1, "ends at {last} s");
    // AND SIGTERM stops it cleanly
    drop(ws);
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(
        unsafe { libc::kill(run.child.id() as i32, libc::SIGTERM) },
        0
    );
    let deadline = Instant::now() + TIMEOUT;
    let status = loop {
        if let Some(s) = run.child.try_wait().unwrap() {
            break s;
        }
        assert!(
            Instant::now() < deadline,
            "sitl scenario --view did not stop"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status:?}");
}

#[test]
fn test_the_scene_carries_the_plants_sea() {
    // GIVEN a run on a moving sea (the overlay draws it from a seeded spectrum)
    let dir = tempfile::tempdir().unwrap();
    let mut run = spawn(
        dir.path(),
        &[
            "--overlay",
            "params/overlays/sea-state-2.toml",
            "--speedup",
            "2",
            "--view",
            "127.0.0.1:0",
        ],
    );
    let waves = PathBuf::from(run.line("waves "));
    let addr = run.view_addr();
    // THEN the scene's surface is that sea: the components of the run's waves.csv, in its order
    let mut ws = Ws::connect(addr).unwrap();
    let hello = json(&ws.text().unwrap());
    let surface = &hello["scene"]["surface"];
    assert_eq!(surface["kind"], "waves", "{surface}");
    let comps = surface["components"].as_array().unwrap();
    let table = std::fs::read_to_string(workspace_root().join(waves)).unwrap();
    let sea = sitl::plant::surface::parse_table_csv(&table).unwrap();
    assert!(!sea.is_empty());
    assert_eq!(comps.len(), sea.len());
    for (c, w) in comps.iter().zip(&sea) {
        let c: Vec<f64> = c
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let want = [w.amplitude_m, w.omega_rad_s, w.direction_rad, w.phase_rad];
        for (got, want) in c.iter().zip(want) {
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "{c:?} vs {w:?}"
            );
        }
    }
    assert!(surface["gravity_m_s2"].as_f64().unwrap() > 9.0);
}
