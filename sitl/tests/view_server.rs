//! The live view (`sitl run --view`) against the real binary over real TCP: the page and its
//! embedded assets answer, the stream carries the documented schema (docs/view.md), stalled and
//! hostile clients (never reading, too many, junk, oversized) neither stall the loop nor change
//! what it computes: the state CSV of a run with the view and its clients is the one of a
//! `--speedup inf` run without, byte for byte. The in-process test with a scripted flight and a server that takes
//! every snapshot is `sim::runner::tests::test_the_live_view_changes_nothing_computed`.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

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
    let mut child = Command::new(env!("CARGO_BIN_EXE_sitl"))
        .arg("run")
        .args(["--data-dir", &dir.display().to_string()])
        .args(["--log-dir", &dir.join("logs").display().to_string()])
        .args(["--gcs-bind", "127.0.0.1:0", "--sdk-bind", "127.0.0.1:0"])
        // Remotes nobody listens on (never QGroundControl's 14550 on the test machine).
        .args(["--gcs-remote", "127.0.0.1:9", "--sdk-remote", "127.0.0.1:9"])
        .args(extra)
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
