//! The firmware image in QEMU: started, fed and read over the exchange of `firmware_core::pil`
//! on the emulator's stdin/stdout (semihosting on the image's side), its stderr forwarded (a
//! panic or HardFault prints where).

use anyhow::{anyhow, bail, Context};
use firmware_core::autopilot::BootConfig;
use firmware_core::feedback::{Actuators, Feedback};
use firmware_core::flight::Setpoint;
use firmware_core::params::{Param, ParamStore};
use firmware_core::pil::{self, Kind, Reader, Writer};
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};

/// The emulator the image runs in.
pub const QEMU: &str = "qemu-system-arm";
/// Where the image is built (docs/pil.md), relative to the workspace's `target/`.
const IMAGE_IN_TARGET: &str = "pil/thumbv7em-none-eabihf/release/firmware-pil";
/// How to build it.
pub const BUILD_HINT: &str =
    "build it with: (cd firmware-pil && CARGO_TARGET_DIR=../target/pil cargo build --release)";

/// What the image says at reset.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Hello {
    /// size_of::<Autopilot>() on the target [B].
    pub autopilot_bytes: u32,
    /// .data [B].
    pub data_bytes: u32,
    /// .bss [B].
    pub bss_bytes: u32,
    /// Flash used: vector table, .text, .rodata, .data's load image [B].
    pub flash_bytes: u32,
    /// Instructions per tick of the board's counter x 1024 (calibrated at reset).
    pub instructions_per_tick_x1024: u32,
}

/// The cost of one step as the image counted it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepCost {
    /// Instructions of the control step (`Autopilot::step` or `FlightController::step`).
    pub step: u32,
    /// Instructions of draining the outgoing frames (`poll_transmit` until empty).
    pub transmit: u32,
}

/// The image, running.
pub struct Image {
    child: Child,
    tx: BufWriter<ChildStdin>,
    rx: BufReader<ChildStdout>,
    tx_seq: u32,
    rx_seq: u32,
    stderr: Arc<Mutex<String>>,
    hello: Hello,
    frame: Vec<u8>,
}

/// The image's path: `$UAUV_PIL_IMAGE`, else `target/pil/...` beside the running binary's
/// `target/` (cargo's layout), else the same under the current directory.
pub fn image_path() -> anyhow::Result<PathBuf> {
    if let Some(p) = std::env::var_os("UAUV_PIL_IMAGE") {
        return Ok(PathBuf::from(p));
    }
    let mut candidates = Vec::new();
    if let Ok(exe) = std::env::current_exe() {
        // target/release/sitl (or target/release/deps/test-...) -> target/
        for up in exe.ancestors().skip(1).take(3) {
            if up.file_name().is_some_and(|n| n == "target") {
                candidates.push(up.join(IMAGE_IN_TARGET));
            }
        }
    }
    candidates.push(Path::new("target").join(IMAGE_IN_TARGET));
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| {
            anyhow!(
                "no PIL firmware image at {} (or set UAUV_PIL_IMAGE); {BUILD_HINT}",
                candidates[0].display()
            )
        })
}

/// True when the emulator is on the PATH.
pub fn qemu_found() -> bool {
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|d| d.join(QEMU).is_file()))
}

impl Image {
    /// Start QEMU's netduinoplus2 on the image at `elf` (instruction counting on, semihosting
    /// to our pipes) and read its hello.
    pub fn start(elf: &Path) -> anyhow::Result<Self> {
        if !qemu_found() {
            bail!(
                "--pil needs {QEMU} (QEMU's Arm system emulator) on the PATH: install it with \
                 `apt-get install qemu-system-arm` (Debian/Ubuntu), `dnf install qemu-system-arm` \
                 (Fedora) or `brew install qemu` (macOS)"
            );
        }
        let mut child = Command::new(QEMU)
            .args(["-M", "netduinoplus2", "-nodefaults", "-display", "none"])
            .args(["-monitor", "none", "-serial", "none"])
            .args(["-semihosting-config", "enable=on,target=native"])
            // One instruction per virtual nanosecond: the image's counter counts instructions,
            // deterministically.
            .args(["-icount", "shift=0"])
            .arg("-kernel")
            .arg(elf)
            // Extra emulator flags for debugging (e.g. `-d exec,nochain -D FILE`).
            .args(
                std::env::var("UAUV_PIL_QEMU_ARGS")
                    .unwrap_or_default()
                    .split_whitespace(),
            )
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start {QEMU}"))?;
        let stderr = Arc::new(Mutex::new(String::new()));
        let mut err = child.stderr.take().context("no stderr")?;
        let sink = stderr.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 1024];
            while let Ok(n) = err.read(&mut buf) {
                if n == 0 {
                    break;
                }
                let text = String::from_utf8_lossy(&buf[..n]).into_owned();
                eprint!("{text}");
                if let Ok(mut s) = sink.lock() {
                    s.push_str(&text);
                }
            }
        });
        let tx = BufWriter::new(child.stdin.take().context("no stdin")?);
        let rx = BufReader::new(child.stdout.take().context("no stdout")?);
        let mut image = Self {
            child,
            tx,
            rx,
            tx_seq: 0,
            rx_seq: 0,
            stderr,
            hello: Hello::default(),
            frame: vec![0; pil::MAX_FRAME],
        };
        let p = image.expect(Kind::Hello)?;
        let mut r = Reader::new(&p);
        image.hello = (|| {
            Ok::<_, pil::FrameError>(Hello {
                autopilot_bytes: r.u32()?,
                data_bytes: r.u32()?,
                bss_bytes: r.u32()?,
                flash_bytes: r.u32()?,
                instructions_per_tick_x1024: r.u32()?,
            })
        })()
        .map_err(|e| anyhow!("PIL hello: {e}"))?;
        Ok(image)
    }

    /// What the image said at reset.
    pub fn hello(&self) -> Hello {
        self.hello
    }

    /// Send one frame (buffered until the next read).
    fn send(&mut self, kind: Kind, payload: &[u8]) -> anyhow::Result<()> {
        let n = pil::encode(kind, self.tx_seq, payload, &mut self.frame);
        self.tx_seq = self.tx_seq.wrapping_add(1);
        self.tx
            .write_all(&self.frame[..n])
            .map_err(|e| self.died(format!("cannot write to the image: {e}")))
    }

    /// Why the image stopped talking: its stderr and exit status, if it stopped.
    fn died(&mut self, what: String) -> anyhow::Error {
        std::thread::sleep(std::time::Duration::from_millis(100));
        let status = self.child.try_wait().ok().flatten();
        let err = self.stderr.lock().map(|s| s.clone()).unwrap_or_default();
        let mut msg = format!("PIL: {what}");
        if let Some(s) = status {
            msg.push_str(&format!("; {QEMU} exited ({s})"));
        }
        if !err.trim().is_empty() {
            msg.push_str(&format!("; it said: {}", err.trim()));
        }
        anyhow!(msg)
    }

    /// The next frame from the image: checked (magic, version, CRC, sequence).
    pub fn recv(&mut self) -> anyhow::Result<(Kind, Vec<u8>)> {
        self.tx
            .flush()
            .map_err(|e| self.died(format!("cannot write to the image: {e}")))?;
        let mut h = [0u8; pil::HEADER_LEN];
        if let Err(e) = self.rx.read_exact(&mut h) {
            return Err(self.died(format!("the image stopped answering ({e})")));
        }
        let (kind, seq, len) = pil::parse_header(&h)
            .map_err(|e| self.died(format!("bad frame from the image: {e}")))?;
        let mut f = h.to_vec();
        f.resize(pil::HEADER_LEN + len + 4, 0);
        if let Err(e) = self.rx.read_exact(&mut f[pil::HEADER_LEN..]) {
            return Err(self.died(format!("the image stopped mid-frame ({e})")));
        }
        pil::check_crc(&f).map_err(|e| self.died(format!("bad frame from the image: {e}")))?;
        if seq != self.rx_seq {
            let e = pil::FrameError::Sequence {
                expected: self.rx_seq,
                got: seq,
            };
            return Err(self.died(format!("bad frame from the image: {e}")));
        }
        self.rx_seq = self.rx_seq.wrapping_add(1);
        let payload = f[pil::HEADER_LEN..pil::HEADER_LEN + len].to_vec();
        if kind == Kind::Error {
            let text = String::from_utf8_lossy(&payload).into_owned();
            return Err(self.died(format!("the image refused a frame: {text}")));
        }
        Ok((kind, payload))
    }

    /// The next frame, which must be of `kind`.
    fn expect(&mut self, kind: Kind) -> anyhow::Result<Vec<u8>> {
        let (k, p) = self.recv()?;
        if k != kind {
            return Err(self.died(format!("expected {kind:?} from the image, got {k:?}")));
        }
        Ok(p)
    }

    /// Boot `target` with `boot` and every parameter of `params` that differs from its default
    /// (in table order), and `signing` (a signing record) if given.
    pub fn boot(
        &mut self,
        target: pil::Target,
        boot: &BootConfig,
        params: &ParamStore,
        signing: Option<&[u8]>,
    ) -> anyhow::Result<()> {
        let mut buf = [0u8; 64];
        let mut w = Writer::new(&mut buf);
        w.u8(match target {
            pil::Target::Autopilot => 0,
            pil::Target::FlightController => 1,
        });
        w.u8(boot.system_id);
        w.f64(boot.home_lat_deg);
        w.f64(boot.home_lon_deg);
        w.f32(boot.home_alt_amsl_m);
        w.u64(boot.unix_time_at_boot_us);
        let n = w.len();
        self.send(Kind::Boot, &buf[..n])?;
        let defaults = ParamStore::new();
        for p in (0..).map_while(Param::from_index) {
            let v = params.get(p);
            if v.to_bits() == defaults.get(p).to_bits() {
                continue;
            }
            let mut w = Writer::new(&mut buf);
            w.u16(p.index() as u16);
            w.f32(v);
            let n = w.len();
            self.send(Kind::Param, &buf[..n])?;
        }
        if let Some(rec) = signing {
            self.send(Kind::Signing, rec)?;
        }
        self.send(Kind::Start, &[])?;
        self.expect(Kind::Ready)?;
        Ok(())
    }

    /// One received datagram (autopilot target), handled at `now_us`, link time `link_us`.
    pub fn datagram(
        &mut self,
        now_us: u64,
        link_us: u64,
        peer: u8,
        bytes: &[u8],
    ) -> anyhow::Result<()> {
        let mut buf = vec![0u8; 17 + bytes.len()];
        let mut w = Writer::new(&mut buf);
        w.u64(now_us);
        w.u64(link_us);
        w.u8(peer);
        w.put(bytes);
        if w.len() > pil::MAX_PAYLOAD {
            // Longer than any MAVLink frame: the firmware drops it as garbage either way;
            // what reaches the image is cut to the payload limit, as a radio's MTU would.
            tracing::debug!("PIL: datagram of {} bytes cut", bytes.len());
        }
        let n = w.len().min(pil::MAX_PAYLOAD);
        self.send(Kind::Datagram, &buf[..n])
    }

    /// One control step: returns the commands, the frames the step queued (autopilot target),
    /// and its cost.
    pub fn step(
        &mut self,
        now_us: u64,
        link_us: u64,
        fb: &Feedback,
        input: StepInput<'_>,
        frames: &mut Vec<Vec<u8>>,
    ) -> anyhow::Result<(Actuators, StepCost)> {
        let mut buf = [0u8; 160];
        let mut w = Writer::new(&mut buf);
        w.u64(now_us);
        w.u64(link_us);
        pil::put_feedback(&mut w, fb);
        match input {
            StepInput::Scenario(sp, armed) => {
                pil::put_setpoint(&mut w, sp);
                w.u8(u8::from(armed));
            }
            StepInput::Autopilot(sensors) => pil::put_sensors(&mut w, sensors),
        }
        let n = w.len();
        self.send(Kind::Step, &buf[..n])?;
        loop {
            let (k, p) = self.recv()?;
            match k {
                Kind::TxFrame => frames.push(p),
                Kind::StepDone => {
                    let mut r = Reader::new(&p);
                    let out = (|| {
                        Ok::<_, pil::FrameError>((
                            pil::get_actuators(&mut r)?,
                            StepCost {
                                step: r.u32()?,
                                transmit: r.u32()?,
                            },
                        ))
                    })();
                    return out.map_err(|e| self.died(format!("bad step reply: {e}")));
                }
                other => return Err(self.died(format!("unexpected {other:?} in a step"))),
            }
        }
    }

    /// End the run: the stack's high-water mark [B]; the emulator exits.
    pub fn finish(mut self) -> anyhow::Result<u32> {
        self.send(Kind::End, &[])?;
        let p = self.expect(Kind::Report)?;
        let hw = Reader::new(&p)
            .u32()
            .map_err(|e| anyhow!("PIL report: {e}"))?;
        let _ = self.child.wait();
        Ok(hw)
    }

    /// Write raw bytes to the image (tests: a corrupted or reordered frame).
    #[doc(hidden)]
    pub fn inject_raw(&mut self, bytes: &[u8]) -> anyhow::Result<()> {
        self.tx.write_all(bytes)?;
        Ok(())
    }

    /// Frame sequence number the next sent frame gets (tests).
    #[doc(hidden)]
    pub fn next_tx_seq(&self) -> u32 {
        self.tx_seq
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// What a step carries besides the feedback.
#[derive(Clone, Copy, Debug)]
pub enum StepInput<'a> {
    /// The flight controller alone: the scenario's setpoint and whether it is armed.
    Scenario(&'a Setpoint, bool),
    /// The whole autopilot: its sensor readings (handed to `Autopilot::sense`).
    Autopilot(&'a firmware_core::sensors::Sensors),
}
