//! The link to the host: semihosting file I/O on the emulator's own stdin and stdout (pipes the
//! SITL holds), and its stderr for faults. Chosen over an emulated UART because QEMU's UART moves
//! one byte per main-loop turn (~12 kB/s, ~100 steps/s) while a semihosting call moves a whole
//! frame (~40 k round trips/s); the cost is that semihosting stops the core (no concern in
//! lock-step: the host waits anyway), and on a real board it needs a debug probe (docs/pil.md).

use cortex_m_semihosting::syscall;

/// An open host file.
#[derive(Clone, Copy)]
pub struct HostFile(usize);

/// Open `path` (NUL-terminated) with semihosting mode `mode` (1 = "rb", 5 = "wb").
fn open(path: &[u8], mode: usize) -> Option<HostFile> {
    // SAFETY: SYS_OPEN reads `path.len() - 1` bytes at `path` (the NUL is not counted).
    let h = unsafe { syscall!(OPEN, path.as_ptr(), mode, path.len() - 1) } as isize;
    (h >= 0).then_some(HostFile(h as usize))
}

/// The exchange's two ends and the fault channel.
pub struct HostLink {
    rx: HostFile,
    tx: HostFile,
}

impl HostLink {
    /// Open stdin and stdout of the emulator.
    pub fn open() -> Option<Self> {
        Some(Self {
            rx: open(b"/dev/stdin\0", 1)?,
            tx: open(b"/dev/stdout\0", 5)?,
        })
    }

    /// Fill `buf` (false at end of input).
    pub fn read_exact(&mut self, buf: &mut [u8]) -> bool {
        let mut at = 0;
        while at < buf.len() {
            let want = buf.len() - at;
            // SAFETY: SYS_READ writes at most `want` bytes at the pointer; returns those not read.
            let left = unsafe { syscall!(READ, self.rx.0, buf[at..].as_mut_ptr(), want) };
            if left >= want {
                return false;
            }
            at += want - left;
        }
        true
    }

    /// Write all of `buf`.
    pub fn write_all(&mut self, buf: &[u8]) {
        // SAFETY: SYS_WRITE reads `buf.len()` bytes at the pointer.
        unsafe { syscall!(WRITE, self.tx.0, buf.as_ptr(), buf.len()) };
    }
}

/// Write `s` to the emulator's stderr (faults and panics; the protocol owns stdout).
pub fn eprint(s: &str) {
    static mut ERR: Option<HostFile> = None;
    // SAFETY: single core, and a fault handler that interrupts this only writes too.
    #[allow(static_mut_refs)]
    unsafe {
        if ERR.is_none() {
            ERR = open(b"/dev/stderr\0", 5);
        }
        if let Some(h) = ERR {
            syscall!(WRITE, h.0, s.as_ptr(), s.len());
        }
    }
}

/// Stop the emulator with success or failure.
pub fn exit(ok: bool) -> ! {
    cortex_m_semihosting::debug::exit(if ok {
        cortex_m_semihosting::debug::EXIT_SUCCESS
    } else {
        cortex_m_semihosting::debug::EXIT_FAILURE
    });
    #[allow(clippy::empty_loop)]
    loop {}
}

/// A `core::fmt::Write` to stderr.
pub struct Stderr;

impl core::fmt::Write for Stderr {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        eprint(s);
        Ok(())
    }
}
