//! A flight-controller-shaped entry point over firmware-core, built for thumbv7em-none-eabihf.
#![no_std]

use core::panic::PanicInfo;
use firmware_core::autopilot::{Autopilot, BootConfig};
use firmware_core::feedback::Feedback;

static mut AUTOPILOT: Option<Autopilot> = None;

/// Boot the autopilot (called once by the board's reset handler).
#[no_mangle]
pub extern "C" fn fw_init(system_id: u8) {
    let boot = BootConfig::new(system_id, 0.0, 0.0, 0.0);
    // SAFETY: single-threaded bare-metal main loop; no interrupt touches AUTOPILOT.
    unsafe { AUTOPILOT = Some(Autopilot::new(boot)) };
}

/// One control step; writes four rotor speed commands and the arm angle command.
#[no_mangle]
pub extern "C" fn fw_step(now_us: u64, rotor_cmd_rad_s: *mut f32, arm_cmd_rad: *mut f32) {
    // SAFETY: see fw_init; the pointers come from the board code and point at 4 and 1 floats.
    #[allow(static_mut_refs)]
    unsafe {
        if let Some(ap) = AUTOPILOT.as_mut() {
            let out = ap.step(now_us, &Feedback::at_rest());
            for (i, w) in out.rotor_omega_cmd_rad_s.iter().enumerate() {
                *rotor_cmd_rad_s.add(i) = *w;
            }
            *arm_cmd_rad = out.arm_angle_cmd_rad;
        }
    }
}

/// Feed one received datagram and drain one outgoing frame into `out` (280 bytes); returns its length.
#[no_mangle]
pub extern "C" fn fw_link(now_us: u64, rx: *const u8, rx_len: usize, out: *mut u8) -> usize {
    // SAFETY: see fw_init; rx points at rx_len bytes, out at 280 bytes.
    #[allow(static_mut_refs)]
    unsafe {
        let Some(ap) = AUTOPILOT.as_mut() else { return 0 };
        ap.handle_datagram(now_us, 0, core::slice::from_raw_parts(rx, rx_len));
        let out = core::slice::from_raw_parts_mut(out, 280);
        ap.poll_transmit(out).unwrap_or(0)
    }
}

#[panic_handler]
fn panic(_info: &PanicInfo) -> ! {
    loop {}
}
