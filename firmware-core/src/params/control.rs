//! Parameter group: control (CONTROL helper), read by `flight::FlightConfig::from_params`. See
//! [`super`] for the table these rows join.
//!
//! - `SMC_A*` / `SMC_W*`: sliding-mode gains in air / in water (eqs. 23-28): `Z` altitude, `XY`
//!   horizontal position, `RP` roll and pitch, `YW` yaw; `K1`, `K2` surface, `LAM` switching gain,
//!   `DLT` boundary layer of eq. (27).
//! - `LIM_*`: tilt and speed limits per medium (`_A` air, `_W` water).
//! - `MOD_*`: the Figure 5 mode machine's guards, timeouts and layer behaviour.
//! - `SMC_A_ROBUST` / `SMC_W_ROBUST`, `SMC_*_KI`, `SMC_*_IMAX`: the robust laws per medium (issue
//!   8, `docs/control.md`): integral sliding surfaces (k_I, and the bound of each integral in the
//!   law's output unit) and the water drag fed forward at the commanded vertical velocity. With
//!   the switch at 0 the medium flies the paper's laws as printed (today's scenario CSVs).
//!
//! The controller's model of the vehicle is the [`super::vehicle`] group. `params/controller.toml`
//! lists this group's defaults (not the vehicle's); a test keeps the two equal.

/// This group's rows, handed on by `next_group!` (see [`super`]).
macro_rules! control_rows {
    ([$($rest:ident),*] $($rows:tt)*) => {
        next_group! { [$($rest),*] $($rows)* Control {
            // --- sliding-mode gains in air ---
            SMC_AZ_K1: real(1.5, 0.01, 100.0, "1/s", "Air altitude surface k1 (eq. 23)"),
            SMC_AZ_K2: real(1.0, 0.01, 100.0, "", "Air altitude surface k2 (eq. 23)"),
            SMC_AZ_LAM: real(6.0, 0.01, 200.0, "N", "Air altitude switching gain (eq. 26)"),
            SMC_AZ_DLT: real(0.5, 0.001, 50.0, "m/s", "Air altitude boundary layer (eq. 27)"),
            SMC_AXY_K1: real(1.5, 0.01, 100.0, "1/s", "Air x/y surface k1"),
            SMC_AXY_K2: real(1.0, 0.01, 100.0, "", "Air x/y surface k2"),
            SMC_AXY_LAM: real(5.0, 0.01, 100.0, "m/s^2", "Air x/y switching gain"),
            SMC_AXY_DLT: real(0.5, 0.001, 50.0, "m/s", "Air x/y boundary layer"),
            SMC_ARP_K1: real(6.0, 0.01, 100.0, "1/s", "Air roll/pitch surface k1 (eq. 28)"),
            SMC_ARP_K2: real(1.0, 0.01, 100.0, "", "Air roll/pitch surface k2 (eq. 28)"),
            SMC_ARP_LAM: real(0.8, 0.001, 50.0, "N m", "Air roll/pitch switching gain (eq. 28)"),
            SMC_ARP_DLT: real(1.0, 0.001, 50.0, "rad/s", "Air roll/pitch boundary layer"),
            SMC_AYW_K1: real(2.0, 0.01, 100.0, "1/s", "Air yaw surface k1 (eq. 28)"),
            SMC_AYW_K2: real(1.0, 0.01, 100.0, "", "Air yaw surface k2 (eq. 28)"),
            SMC_AYW_LAM: real(0.05, 0.0001, 50.0, "N m", "Air yaw switching gain (eq. 28)"),
            SMC_AYW_DLT: real(0.5, 0.001, 50.0, "rad/s", "Air yaw boundary layer"),
            // --- sliding-mode gains in water ---
            SMC_WZ_K1: real(1.0, 0.01, 100.0, "1/s", "Water altitude surface k1 (eq. 23)"),
            SMC_WZ_K2: real(1.0, 0.01, 100.0, "", "Water altitude surface k2 (eq. 23)"),
            SMC_WZ_LAM: real(4.0, 0.01, 200.0, "N", "Water altitude switching gain (eq. 26)"),
            SMC_WZ_DLT: real(0.5, 0.001, 50.0, "m/s", "Water altitude boundary layer (eq. 27)"),
            SMC_WXY_K1: real(1.0, 0.01, 100.0, "1/s", "Water x/y surface k1"),
            SMC_WXY_K2: real(1.0, 0.01, 100.0, "", "Water x/y surface k2"),
            SMC_WXY_LAM: real(1.0, 0.01, 100.0, "m/s^2", "Water x/y switching gain"),
            SMC_WXY_DLT: real(0.5, 0.001, 50.0, "m/s", "Water x/y boundary layer"),
            SMC_WRP_K1: real(5.0, 0.01, 100.0, "1/s", "Water roll/pitch surface k1 (eq. 28)"),
            SMC_WRP_K2: real(1.0, 0.01, 100.0, "", "Water roll/pitch surface k2 (eq. 28)"),
            SMC_WRP_LAM: real(0.6, 0.001, 50.0, "N m", "Water roll/pitch switching gain (eq. 28)"),
            SMC_WRP_DLT: real(1.0, 0.001, 50.0, "rad/s", "Water roll/pitch boundary layer"),
            SMC_WYW_K1: real(2.0, 0.01, 100.0, "1/s", "Water yaw surface k1 (eq. 28)"),
            SMC_WYW_K2: real(1.0, 0.01, 100.0, "", "Water yaw surface k2 (eq. 28)"),
            SMC_WYW_LAM: real(0.3, 0.0001, 50.0, "N m", "Water yaw switching gain (eq. 28)"),
            SMC_WYW_DLT: real(0.5, 0.001, 50.0, "rad/s", "Water yaw boundary layer"),
            // --- limits ---
            LIM_TILT_A: real(0.4, 0.05, 1.2, "rad", "Max tilt of the thrust axis in air"),
            LIM_TILT_W: real(0.45, 0.05, 1.2, "rad", "Max tilt of the thrust axis in water"),
            LIM_VXY_A: real(3.5, 0.05, 20.0, "m/s", "Max horizontal speed in air"),
            LIM_VUP_A: real(3.5, 0.05, 20.0, "m/s", "Max climb speed in air"),
            LIM_VDN_A: real(1.5, 0.05, 20.0, "m/s", "Max descent speed in air"),
            LIM_VXY_W: real(0.6, 0.05, 5.0, "m/s", "Max horizontal speed in water"),
            LIM_VUP_W: real(0.5, 0.05, 5.0, "m/s", "Max rise speed in water"),
            LIM_VDN_W: real(0.6, 0.05, 5.0, "m/s", "Max dive speed in water"),
            // --- modes (Figure 5) ---
            MOD_TILT_OK: real(0.05, 0.005, 0.5, "rad", "Flip guard: max |roll|, |pitch|"),
            MOD_RATE_OK: real(0.2, 0.01, 5.0, "rad/s", "Flip guard: max |p|, |q|"),
            MOD_W_SLOW: real(60.0, 0.0, 1000.0, "rad/s", "Flip guard: rotors slowed below this"),
            MOD_ARM_TOL: real(0.05, 0.005, 0.5, "rad", "Flip complete: arm angle within this"),
            MOD_LYR_VZ: real(0.5, 0.05, 5.0, "m/s", "Vertical speed inside the layer"),
            MOD_MARGIN: real(0.1, 0.0, 2.0, "m", "Aim this far past the layer when crossing"),
            MOD_XY_RAD: real(1.0, 0.05, 1000.0, "m", "Cross the surface only this close to target"),
            MOD_VXY_OK: real(0.05, 0.01, 5.0, "m/s", "Cross vertically only below this speed"),
            MOD_XY_OK: real(0.05, 0.01, 5.0, "m", "Cross vertically only this close to the point"),
            MOD_DEC_TMO: real(8.0, 0.5, 120.0, "s", "ENTRY_DECEL timeout (fallback SURFACE)"),
            MOD_FLIP_TMO: real(3.0, 0.5, 60.0, "s", "Arm flip timeout (fallback SURFACE)"),
            MOD_DIVE_TMO: real(6.0, 0.5, 120.0, "s", "ENTRY_DIVE timeout (fallback SURFACE)"),
            MOD_EXIT_TMO: real(6.0, 0.5, 120.0, "s", "EXIT_ACCEL timeout (fallback SURFACE)"),
            MOD_RETRY_S: real(5.0, 0.0, 600.0, "s", "Wait in SURFACE before retrying"),
            // --- robust laws (issue 8): integral sliding surfaces, drag fed forward ---
            SMC_A_ROBUST: int(1, 0, 1, "", "Air: robust laws on (1) or the paper's as printed (0)"),
            SMC_AZ_KI: real(1.0, 0.0, 50.0, "1/s", "Air altitude integral pole k_I"),
            SMC_AZ_IMAX: real(5.0, 0.0, 50.0, "N", "Air altitude integral bound"),
            SMC_AXY_KI: real(0.5, 0.0, 50.0, "1/s", "Air x/y integral pole k_I"),
            SMC_AXY_IMAX: real(1.5, 0.0, 20.0, "m/s^2", "Air x/y integral bound"),
            SMC_ARP_KI: real(3.0, 0.0, 50.0, "1/s", "Air roll/pitch integral pole k_I"),
            SMC_ARP_IMAX: real(0.2, 0.0, 10.0, "N m", "Air roll/pitch integral bound"),
            SMC_AYW_KI: real(1.0, 0.0, 50.0, "1/s", "Air yaw integral pole k_I"),
            SMC_AYW_IMAX: real(0.03, 0.0, 10.0, "N m", "Air yaw integral bound"),
            SMC_ACU_ACC: real(0.7, 0.0, 10.0, "m/s^2", "Air catch-up after a crossing: max accel (0 off)"),
            SMC_W_ROBUST: int(1, 0, 1, "", "Water: robust laws on (1) or the paper's as printed (0)"),
            SMC_WZ_KI: real(1.5, 0.0, 50.0, "1/s", "Water altitude integral pole k_I"),
            SMC_WZ_IMAX: real(6.0, 0.0, 50.0, "N", "Water altitude integral bound"),
            SMC_WXY_KI: real(0.5, 0.0, 50.0, "1/s", "Water x/y integral pole k_I"),
            SMC_WXY_IMAX: real(1.0, 0.0, 20.0, "m/s^2", "Water x/y integral bound"),
            SMC_WRP_KI: real(1.0, 0.0, 50.0, "1/s", "Water roll/pitch integral pole k_I"),
            SMC_WRP_IMAX: real(0.2, 0.0, 10.0, "N m", "Water roll/pitch integral bound"),
            SMC_WYW_KI: real(1.0, 0.0, 50.0, "1/s", "Water yaw integral pole k_I"),
            SMC_WYW_IMAX: real(0.1, 0.0, 10.0, "N m", "Water yaw integral bound"),
            SMC_WCU_ACC: real(0.6, 0.0, 10.0, "m/s^2", "Water catch-up after a crossing: max accel (0 off)"),
            SMC_WCUR_KI: real(0.5, 0.0, 50.0, "1/s", "Water current estimate gain"),
            SMC_WCUR_MAX: real(0.5, 0.0, 2.0, "m/s", "Water current estimate bound"),
            SMC_WDRG_KI: real(2.0, 0.0, 100.0, "s^2/m^2", "Water drag scale estimate gain"),
            SMC_WDRG_MAX: real(0.7, 0.0, 0.9, "", "Water drag scale estimate bound of |k - 1|"),
        } }
    };
}
