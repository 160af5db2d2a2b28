//! The PIL image: firmware-core's autopilot (or its flight controller alone, for scenarios) on a
//! bare-metal Cortex-M4F, stepped in lock-step by the SITL host over the exchange of
//! `firmware_core::pil` (docs/pil.md). Each step's instructions are counted with the board's
//! tick counter, calibrated at reset; the stack is painted at reset and its high-water mark
//! reported at the end.
#![no_std]
#![no_main]

mod board;
mod host_link;

use board::{elapsed_ticks, Board};
use core::fmt::Write as _;
use core::mem::MaybeUninit;
use cortex_m_rt::{entry, exception, ExceptionFrame};
use firmware_core::autopilot::{Autopilot, BootConfig};
use firmware_core::flight::FlightController;
use firmware_core::params::{Param, ParamStore};
use firmware_core::pil::{self, FrameError, Kind, Reader, Target, Writer};
use host_link::HostLink;

/// The autopilot's slot: built in place by `Autopilot::init` (never on the stack).
static mut AUTOPILOT: MaybeUninit<Autopilot> = MaybeUninit::uninit();
/// The flight controller's slot (scenarios) and its parameters.
static mut FC: MaybeUninit<FlightController> = MaybeUninit::uninit();
static mut PARAMS: MaybeUninit<ParamStore> = MaybeUninit::uninit();
/// The word the stack is painted with.
const PAINT: u32 = 0xA5A5_A5A5;
/// Iterations of the calibration loop (two instructions each).
const CAL_LOOPS: u32 = 50_000;
/// Most frames drained after a step (the host's guard is the same).
const MAX_FRAMES_PER_STEP: usize = 1024;

extern "C" {
    static mut __sheap: u32;
    static _stack_start: u32;
    static __sdata: u32;
    static __edata: u32;
    static __sbss: u32;
    static __ebss: u32;
    static __sidata: u32;
}

/// Paint the free RAM between the statics and the stack with [`PAINT`].
#[inline(never)]
fn paint_stack() {
    let sp = cortex_m::register::msp::read() as usize;
    // SAFETY: the words from the end of .bss to 256 bytes below the stack pointer are unused.
    unsafe {
        let mut p = core::ptr::addr_of_mut!(__sheap);
        while (p as usize) < sp - 256 {
            p.write_volatile(PAINT);
            p = p.add(1);
        }
    }
}

/// Bytes of stack ever used: from the top down to the lowest word no longer painted.
fn stack_high_water() -> u32 {
    // SAFETY: reads of RAM between the end of .bss and the stack's top.
    unsafe {
        let top = core::ptr::addr_of!(_stack_start) as usize;
        let mut p = core::ptr::addr_of!(__sheap);
        while (p as usize) < top && p.read_volatile() == PAINT {
            p = p.add(1);
        }
        (top - p as usize) as u32
    }
}

/// Instructions per tick x 1024, from a loop of known length (under `-icount` QEMU moves its
/// clock by instructions, so the ratio is exact; on silicon it is cycles instead).
fn calibrate(b: &impl Board) -> u32 {
    let t0 = b.ticks();
    // SAFETY: a counted loop on one register.
    unsafe {
        core::arch::asm!("1:", "subs {0}, #1", "bne 1b", inout(reg) CAL_LOOPS => _);
    }
    let ticks = elapsed_ticks(t0, b.ticks()).max(1);
    ((2 * CAL_LOOPS as u64 * 1024) / ticks as u64) as u32
}

/// The exchange's state at the image's end.
struct Exchange {
    link: HostLink,
    rx_seq: u32,
    tx_seq: u32,
    frame: [u8; pil::MAX_FRAME],
    out: [u8; pil::MAX_FRAME],
}

impl Exchange {
    fn send(&mut self, kind: Kind, payload: &[u8]) {
        let n = pil::encode(kind, self.tx_seq, payload, &mut self.out);
        self.tx_seq = self.tx_seq.wrapping_add(1);
        let (link, out) = (&mut self.link, &self.out);
        link.write_all(&out[..n]);
    }

    /// The next frame from the host: its kind and payload length (payload at `frame[HEADER..]`).
    fn recv(&mut self) -> Result<(Kind, usize), FrameError> {
        let mut h = [0u8; pil::HEADER_LEN];
        if !self.link.read_exact(&mut h) {
            host_link::eprint("pil: the host closed the link\n");
            host_link::exit(false);
        }
        let (kind, seq, len) = pil::parse_header(&h)?;
        self.frame[..pil::HEADER_LEN].copy_from_slice(&h);
        let end = pil::HEADER_LEN + len + 4;
        if !self.link.read_exact(&mut self.frame[pil::HEADER_LEN..end]) {
            host_link::exit(false);
        }
        pil::check_crc(&self.frame[..end])?;
        if seq != self.rx_seq {
            return Err(FrameError::Sequence {
                expected: self.rx_seq,
                got: seq,
            });
        }
        self.rx_seq = self.rx_seq.wrapping_add(1);
        Ok((kind, len))
    }

    /// Refuse the host's frame and stop.
    fn fail(&mut self, e: FrameError) -> ! {
        let mut text = [0u8; 96];
        let mut w = TextBuf(&mut text, 0);
        let _ = write!(w, "image: {e}");
        let n = w.1;
        self.send(Kind::Error, &text[..n]);
        host_link::eprint("pil: refused a frame from the host\n");
        host_link::exit(false);
    }
}

/// A fixed text buffer for `write!`.
struct TextBuf<'a>(&'a mut [u8], usize);

impl core::fmt::Write for TextBuf<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let n = s.len().min(self.0.len() - self.1);
        self.0[self.1..self.1 + n].copy_from_slice(&s.as_bytes()[..n]);
        self.1 += n;
        Ok(())
    }
}

#[entry]
fn main() -> ! {
    paint_stack();
    let b = board::Current::init(cortex_m::Peripherals::take().unwrap());
    let cal = calibrate(&b);
    let Some(link) = HostLink::open() else {
        host_link::eprint("pil: cannot open the host link (semihosting off?)\n");
        host_link::exit(false);
    };
    let mut x = Exchange {
        link,
        rx_seq: 0,
        tx_seq: 0,
        frame: [0; pil::MAX_FRAME],
        out: [0; pil::MAX_FRAME],
    };
    // The linker's section symbols (addresses only).
    let (data, bss, sidata) = {
        (
            core::ptr::addr_of!(__edata) as u32 - core::ptr::addr_of!(__sdata) as u32,
            core::ptr::addr_of!(__ebss) as u32 - core::ptr::addr_of!(__sbss) as u32,
            core::ptr::addr_of!(__sidata) as u32,
        )
    };
    let mut hello = [0u8; 64];
    let mut w = Writer::new(&mut hello);
    w.u32(core::mem::size_of::<Autopilot>() as u32);
    w.u32(data);
    w.u32(bss);
    // Flash used: from the vector table to the end of .data's load image.
    w.u32(sidata + data - 0x0800_0000);
    w.u32(cal);
    let n = w.len();
    x.send(Kind::Hello, &hello[..n]);

    // SAFETY: single-threaded; each slot is taken once, by the frame that builds it.
    #[allow(static_mut_refs)]
    let mut st = unsafe {
        State {
            target: Target::Autopilot,
            ap_slot: Some(&mut AUTOPILOT),
            fc_slot: Some(&mut FC),
            params_slot: Some(&mut PARAMS),
            ap: None,
            fc: None,
            params: None,
            cal,
        }
    };
    loop {
        let (kind, len) = match x.recv() {
            Ok(k) => k,
            Err(e) => x.fail(e),
        };
        let mut payload = [0u8; pil::MAX_PAYLOAD];
        payload[..len].copy_from_slice(&x.frame[pil::HEADER_LEN..pil::HEADER_LEN + len]);
        if let Err(e) = handle(&mut st, &mut x, &b, kind, &payload[..len]) {
            x.fail(e);
        }
    }
}

/// What the host configured.
struct State {
    target: Target,
    ap_slot: Option<&'static mut MaybeUninit<Autopilot>>,
    fc_slot: Option<&'static mut MaybeUninit<FlightController>>,
    params_slot: Option<&'static mut MaybeUninit<ParamStore>>,
    ap: Option<&'static mut Autopilot>,
    fc: Option<&'static mut FlightController>,
    params: Option<&'static mut ParamStore>,
    cal: u32,
}

/// One frame from the host.
fn handle(
    st: &mut State,
    x: &mut Exchange,
    b: &impl Board,
    kind: Kind,
    payload: &[u8],
) -> Result<(), FrameError> {
    let cal = st.cal;
    let instr = |t0: u32, t1: u32| ((elapsed_ticks(t0, t1) as u64 * cal as u64) >> 10) as u32;
    let mut r = Reader::new(payload);
    let mut reply = [0u8; 64];
    match kind {
        Kind::Boot => {
            st.target = if r.u8()? == 0 {
                Target::Autopilot
            } else {
                Target::FlightController
            };
            let mut boot = BootConfig::new(r.u8()?, r.f64()?, r.f64()?, r.f32()?);
            boot.unix_time_at_boot_us = r.u64()?;
            match st.target {
                Target::Autopilot => {
                    let slot = st.ap_slot.take().ok_or(FrameError::Short)?;
                    st.ap = Some(Autopilot::init(slot, boot));
                }
                Target::FlightController => {
                    let slot = st.params_slot.take().ok_or(FrameError::Short)?;
                    st.params = Some(slot.write(ParamStore::new()));
                }
            }
        }
        Kind::Param => {
            let (i, v) = (r.u16()?, r.f32()?);
            let p = Param::from_index(i as usize).ok_or(FrameError::Short)?;
            let ok = match (&mut st.ap, &mut st.params) {
                (Some(a), _) => a.set_param(p, v).is_ok(),
                (None, Some(s)) => s.set(p, v).is_ok(),
                _ => false,
            };
            if !ok {
                return Err(FrameError::Short);
            }
        }
        Kind::Signing => {
            if let Some(a) = st.ap.as_deref_mut() {
                a.restore_signing(r.rest()).map_err(|_| FrameError::Short)?;
            }
        }
        Kind::Start => {
            if let Some(a) = st.ap.as_deref_mut() {
                let _ = a.take_params_dirty();
            }
            if let Some(s) = st.params.as_deref() {
                let slot = st.fc_slot.take().ok_or(FrameError::Short)?;
                st.fc = Some(slot.write(FlightController::new(s)));
            }
            x.send(Kind::Ready, &[]);
        }
        Kind::Datagram => {
            let (now_us, link_us, peer) = (r.u64()?, r.u64()?, r.u8()?);
            let bytes = r.rest();
            let a = st.ap.as_deref_mut().ok_or(FrameError::Short)?;
            a.set_link_time(link_us);
            a.handle_datagram(now_us, peer, bytes);
        }
        Kind::Step => {
            let (now_us, link_us) = (r.u64()?, r.u64()?);
            let fb = pil::get_feedback(&mut r)?;
            let mut w = Writer::new(&mut reply);
            match st.target {
                Target::Autopilot => {
                    let sensors = pil::get_sensors(&mut r)?;
                    let a = st.ap.as_deref_mut().ok_or(FrameError::Short)?;
                    a.set_link_time(link_us);
                    a.sense(&sensors);
                    let t0 = b.ticks();
                    let act = a.step(now_us, &fb);
                    let t1 = b.ticks();
                    let mut tx_instr = 0;
                    let mut buf = [0u8; 300];
                    for _ in 0..MAX_FRAMES_PER_STEP {
                        let t2 = b.ticks();
                        let polled = a.poll_transmit(&mut buf);
                        tx_instr += instr(t2, b.ticks());
                        let Some(n) = polled else { break };
                        let n = n.min(buf.len());
                        x.send(Kind::TxFrame, &buf[..n]);
                    }
                    pil::put_actuators(&mut w, &act);
                    w.u32(instr(t0, t1));
                    w.u32(tx_instr);
                }
                Target::FlightController => {
                    let sp = pil::get_setpoint(&mut r)?;
                    let armed = r.u8()? != 0;
                    let f = st.fc.as_deref_mut().ok_or(FrameError::Short)?;
                    let t0 = b.ticks();
                    let act = f.step(now_us, &fb, &sp, armed);
                    let t1 = b.ticks();
                    while f.take_event().is_some() {}
                    pil::put_actuators(&mut w, &act);
                    w.u32(instr(t0, t1));
                    w.u32(0);
                }
            }
            let n = w.len();
            x.send(Kind::StepDone, &reply[..n]);
        }
        Kind::End => {
            let mut w = Writer::new(&mut reply);
            w.u32(stack_high_water());
            let n = w.len();
            x.send(Kind::Report, &reply[..n]);
            host_link::exit(true);
        }
        _ => return Err(FrameError::UnknownKind(kind as u8)),
    }
    Ok(())
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    let _ = writeln!(host_link::Stderr, "pil image panicked: {info}");
    host_link::exit(false);
}

#[exception]
unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
    // SAFETY: the System Control Block's fault status registers, read only.
    let (cfsr, hfsr, mmfar, bfar) = unsafe {
        (
            core::ptr::read_volatile(0xE000_ED28 as *const u32),
            core::ptr::read_volatile(0xE000_ED2C as *const u32),
            core::ptr::read_volatile(0xE000_ED34 as *const u32),
            core::ptr::read_volatile(0xE000_ED38 as *const u32),
        )
    };
    let _ = writeln!(
        host_link::Stderr,
        "pil image HardFault at pc 0x{:08x} (lr 0x{:08x}, sp 0x{:08x}): cfsr 0x{cfsr:08x} hfsr \
         0x{hfsr:08x} mmfar 0x{mmfar:08x} bfar 0x{bfar:08x} (addr2line -e the image's ELF)",
        ef.pc(),
        ef.lr(),
        ef as *const _ as u32,
    );
    host_link::exit(false);
}
