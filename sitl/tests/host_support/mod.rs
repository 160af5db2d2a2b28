//! Shared by the `host_*` integration tests: start the real `sitl` binary on free ports with its
//! own data and log directories, talk to it over real UDP with the mavlink crate, stop it with a
//! real signal. Every wait is bounded by a wall-clock timeout that only guards against a hang; no
//! test asserts how fast anything is.
#![allow(dead_code)]

use firmware_core::link::wire::{self, gcs};
use mavlink::dialects::common as mav;
use std::io::{BufRead, BufReader, Read};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Generous guard for anything the SITL must do (a debug build on a loaded 2-core machine).
pub const TIMEOUT: Duration = Duration::from_secs(60);

/// The workspace root: `sitl run` resolves `params/...` against its working directory.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("sitl is a workspace member")
        .to_path_buf()
}

/// A running `sitl run`.
pub struct Sitl {
    child: Child,
    stdout: Arc<Mutex<Vec<String>>>,
    stderr: Arc<Mutex<String>>,
    /// The ground-station endpoint's bound address.
    pub gcs: SocketAddr,
    /// The SDK endpoint's bound address.
    pub sdk: SocketAddr,
    /// The run's tlog.
    pub tlog: PathBuf,
    /// The run's state CSV.
    pub csv: PathBuf,
    /// Stands in for QGroundControl on the default GCS remote (so tests never send to 14550).
    pub gcs_sink: UdpSocket,
    /// Stands in for MAVSDK on the default SDK remote.
    pub sdk_sink: UdpSocket,
}

/// How a run ended.
#[derive(Debug)]
pub struct Finished {
    /// Exit status.
    pub status: ExitStatus,
    /// Every stdout line.
    pub stdout: Vec<String>,
    /// All of stderr.
    pub stderr: String,
}

impl Finished {
    /// The stdout line starting with `sitl: <prefix>`.
    pub fn line(&self, prefix: &str) -> Option<&str> {
        let p = format!("sitl: {prefix}");
        self.stdout
            .iter()
            .find(|l| l.starts_with(&p))
            .map(String::as_str)
    }
}

/// The number in `line` right before `what` (e.g. "12 malformed" -> 12).
pub fn count_before(line: &str, what: &str) -> Option<u64> {
    let i = line.find(what)?;
    line[..i]
        .split_whitespace()
        .last()?
        .trim_matches(|c| c == ',' || c == '(')
        .parse()
        .ok()
}

fn sink() -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    s
}

/// `sitl run` with `data_dir` (logs in `data_dir/logs`), remotes pointed at the returned sinks,
/// bound to ephemeral ports unless `extra` sets binds or an instance; `extra` goes last.
pub fn start(data_dir: &Path, extra: &[&str]) -> Sitl {
    try_start(data_dir, extra).unwrap_or_else(|f| panic!("sitl did not start: {f:#?}"))
}

/// Like [`start`], but a run that exits before it is ready is returned as `Err`.
pub fn try_start(data_dir: &Path, extra: &[&str]) -> Result<Sitl, Finished> {
    let gcs_sink = sink();
    let sdk_sink = sink();
    let mut args: Vec<String> = vec![
        "run".into(),
        "--data-dir".into(),
        data_dir.display().to_string(),
        "--log-dir".into(),
        data_dir.join("logs").display().to_string(),
        "--gcs-remote".into(),
        gcs_sink.local_addr().unwrap().to_string(),
        "--sdk-remote".into(),
        sdk_sink.local_addr().unwrap().to_string(),
    ];
    if !extra
        .iter()
        .any(|a| *a == "--instance" || a.ends_with("-bind"))
    {
        for a in ["--gcs-bind", "127.0.0.1:0", "--sdk-bind", "127.0.0.1:0"] {
            args.push(a.into());
        }
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_sitl"))
        .args(&args)
        .current_dir(workspace_root())
        .env("RUST_LOG", "info")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn sitl");
    let stdout = Arc::new(Mutex::new(Vec::new()));
    let stderr = Arc::new(Mutex::new(String::new()));
    {
        let out = child.stdout.take().unwrap();
        let lines = stdout.clone();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                lines.lock().unwrap().push(l);
            }
        });
        let mut err = child.stderr.take().unwrap();
        let text = stderr.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n) = err.read(&mut buf) {
                if n == 0 {
                    break;
                }
                text.lock()
                    .unwrap()
                    .push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        });
    }
    let deadline = Instant::now() + TIMEOUT;
    loop {
        if stdout.lock().unwrap().iter().any(|l| l == "sitl: ready") {
            break;
        }
        if let Some(status) = child.try_wait().unwrap() {
            std::thread::sleep(Duration::from_millis(200)); // let the readers drain
            return Err(Finished {
                status,
                stdout: stdout.lock().unwrap().clone(),
                stderr: stderr.lock().unwrap().clone(),
            });
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!(
                "sitl not ready within {TIMEOUT:?}: {:?}",
                stdout.lock().unwrap()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let lines = stdout.lock().unwrap().clone();
    let field = |prefix: &str| -> String {
        let l = lines
            .iter()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no line {prefix:?} in {lines:?}"));
        l[prefix.len()..].to_string()
    };
    let bound = |name: &str| -> SocketAddr {
        let rest = field(&format!("sitl: endpoint {name} bound "));
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    let (gcs, sdk) = (bound("gcs"), bound("sdk"));
    let tlog = PathBuf::from(field("sitl: tlog "));
    let csv = PathBuf::from(field("sitl: csv "));
    Ok(Sitl {
        child,
        stdout,
        stderr,
        gcs,
        sdk,
        tlog: workspace_root().join(tlog),
        csv: workspace_root().join(csv),
        gcs_sink,
        sdk_sink,
    })
}

impl Sitl {
    /// The address to send to for a bound endpoint (0.0.0.0 -> loopback).
    pub fn target(addr: SocketAddr) -> SocketAddr {
        if addr.ip().is_unspecified() {
            SocketAddr::from(([127, 0, 0, 1], addr.port()))
        } else {
            addr
        }
    }

    /// Process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Still running?
    pub fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    /// Send `signal` ("INT", "TERM") and wait for the exit.
    pub fn stop(self, signal: &str) -> Finished {
        let ok = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(self.child.id().to_string())
            .status()
            .unwrap();
        assert!(ok.success());
        self.wait()
    }

    /// Wait for the process to exit by itself (e.g. `--duration`).
    pub fn wait(mut self) -> Finished {
        let deadline = Instant::now() + TIMEOUT;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("sitl did not exit within {TIMEOUT:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        // Readers finish when the pipes close.
        let until = Instant::now() + Duration::from_secs(5);
        while Instant::now() < until
            && !self
                .stdout
                .lock()
                .unwrap()
                .iter()
                .any(|l| l.starts_with("sitl: wrote "))
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(50));
        Finished {
            status,
            stdout: self.stdout.lock().unwrap().clone(),
            stderr: self.stderr.lock().unwrap().clone(),
        }
    }
}

impl Drop for Sitl {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A MAVLink client on its own ephemeral UDP port, as pymavlink's `udpout:` would be.
pub struct Client {
    /// The socket.
    pub sock: UdpSocket,
    seq: u8,
    /// Our system id.
    pub sysid: u8,
}

impl Client {
    /// A ground station (sysid 255, compid 190) on an ephemeral port.
    pub fn new() -> Self {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        Self {
            sock,
            seq: 0,
            sysid: 255,
        }
    }

    /// Encode `msg` as MAVLink 2 and send it to `to`.
    pub fn send(&mut self, to: SocketAddr, msg: &mav::MavMessage) {
        let bytes = encode(self.sysid, self.seq, msg);
        self.seq = self.seq.wrapping_add(1);
        self.sock.send_to(&bytes, Sitl::target(to)).unwrap();
    }

    /// Send raw bytes.
    pub fn send_raw(&mut self, to: SocketAddr, bytes: &[u8]) {
        self.sock.send_to(bytes, Sitl::target(to)).unwrap();
    }

    /// A GCS heartbeat to `to`.
    pub fn heartbeat(&mut self, to: SocketAddr) {
        self.send(to, &gcs_heartbeat());
    }

    /// Receive until `pred` accepts a message (resending a heartbeat to `to` every 0.5 s wall, as
    /// a ground station does), or the timeout.
    pub fn wait_for(
        &mut self,
        to: SocketAddr,
        timeout: Duration,
        mut pred: impl FnMut(SocketAddr, &mavlink::MavHeader, &mav::MavMessage) -> bool,
    ) -> Option<(SocketAddr, mavlink::MavHeader, mav::MavMessage)> {
        let deadline = Instant::now() + timeout;
        let mut next_hb = Instant::now();
        let mut buf = [0u8; 2048];
        while Instant::now() < deadline {
            if Instant::now() >= next_hb {
                self.heartbeat(to);
                next_hb = Instant::now() + Duration::from_millis(500);
            }
            let Ok((n, from)) = self.sock.recv_from(&mut buf) else {
                continue;
            };
            for (h, m) in decode_all(&buf[..n]) {
                if pred(from, &h, &m) {
                    return Some((from, h, m));
                }
            }
        }
        None
    }

    /// Wait for a HEARTBEAT from the autopilot `sysid`/1; returns where it came from.
    pub fn wait_heartbeat(&mut self, to: SocketAddr, sysid: u8) -> Option<SocketAddr> {
        self.wait_for(to, TIMEOUT, |_, h, m| {
            matches!(m, mav::MavMessage::HEARTBEAT(_))
                && h.system_id == u32::from(sysid)
                && h.component_id == 1
        })
        .map(|(from, _, _)| from)
    }
}

impl Default for Client {
    fn default() -> Self {
        Self::new()
    }
}

/// Wait on a plain socket (a sink) for a vehicle HEARTBEAT.
pub fn sink_heartbeat(sock: &UdpSocket, sysid: u8) -> Option<SocketAddr> {
    let deadline = Instant::now() + TIMEOUT;
    let mut buf = [0u8; 2048];
    while Instant::now() < deadline {
        let Ok((n, from)) = sock.recv_from(&mut buf) else {
            continue;
        };
        if decode_all(&buf[..n]).iter().any(|(h, m)| {
            matches!(m, mav::MavMessage::HEARTBEAT(_)) && h.system_id == u32::from(sysid)
        }) {
            return Some(from);
        }
    }
    None
}

/// A MAVLink 2 frame of `msg` from `sysid`/190.
pub fn encode(sysid: u8, seq: u8, msg: &mav::MavMessage) -> Vec<u8> {
    wire::encode_frame(msg, sysid, gcs::COMPONENT_ID, seq)
        .raw_bytes()
        .to_vec()
}

/// COMMAND_LONG `command` with params 1..7 `p`, to the vehicle (1/1).
pub fn command(command: mav::MavCmd, p: [f32; 7]) -> mav::MavMessage {
    gcs::command_long(command, p, 1, 1)
}

/// Every CRC-valid common-dialect message in `bytes`.
pub fn decode_all(bytes: &[u8]) -> Vec<(mavlink::MavHeader, mav::MavMessage)> {
    let mut r = mavlink::MavlinkReader::new(bytes);
    let mut out = Vec::new();
    loop {
        match r.read_any_message::<mav::MavMessage>() {
            Ok(m) => out.push(m),
            Err(mavlink::error::MessageReadError::Io(_)) => break,
            Err(_) => continue,
        }
    }
    out
}

/// A ground station's HEARTBEAT.
pub fn gcs_heartbeat() -> mav::MavMessage {
    gcs::heartbeat()
}

/// A PARAM_ID field for `name`.
pub fn param_id(name: &str) -> mavlink::types::CharArray<16> {
    let mut id = [0u8; 16];
    id[..name.len()].copy_from_slice(name.as_bytes());
    id.into()
}

/// The name in a PARAM_ID field.
pub fn id_str(id: &mavlink::types::CharArray<16>) -> String {
    id.to_str()
        .unwrap_or_default()
        .trim_end_matches('\0')
        .to_string()
}

/// PARAM_SET `name` = `value` on `to`; true once the vehicle echoes that value.
pub fn set_param(client: &mut Client, to: SocketAddr, name: &str, value: f32, int: bool) -> bool {
    client.send(
        to,
        &mav::MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
            param_value: if int {
                f32::from_bits(value as i32 as u32) // byte-wise INT32 encoding
            } else {
                value
            },
            target_system: 1,
            target_component: 1,
            param_id: param_id(name),
            param_type: if int {
                mav::MavParamType::MAV_PARAM_TYPE_INT32
            } else {
                mav::MavParamType::MAV_PARAM_TYPE_REAL32
            },
        }),
    );
    client
        .wait_for(
            to,
            TIMEOUT,
            |_, _, m| matches!(m, mav::MavMessage::PARAM_VALUE(p) if id_str(&p.param_id) == name),
        )
        .is_some()
}
