//! A simple battery model for telemetry (not from the paper, which has none): each motor draws
//! `MOTOR_MAX_CURRENT_A (Omega_cmd / Omega_max)^2`, the electronics `IDLE_CURRENT_A`; the charge
//! used integrates the current; the pack voltage falls linearly from 4.2 V to 3.5 V per cell with
//! the charge left, minus a small sag under load. Nothing flies differently on an empty battery;
//! only the pre-arm check (COM_ARM_BAT) reads it.

use crate::link::telemetry::{BatteryState, OMEGA_MAX_RAD_S};

/// Current of one motor at Omega_max [A].
pub const MOTOR_MAX_CURRENT_A: f32 = 15.0;
/// Current of the electronics [A].
pub const IDLE_CURRENT_A: f32 = 0.5;
/// Cell voltage full / empty [V].
pub const CELL_FULL_V: f32 = 4.2;
/// Cell voltage at 0 % [V].
pub const CELL_EMPTY_V: f32 = 3.5;
/// Voltage sag per ampere [V/A] (internal resistance of the pack).
pub const SAG_V_PER_A: f32 = 0.01;

/// The model's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Battery {
    consumed_mah: f32,
    current_a: f32,
    last_us: Option<u64>,
}

impl Default for Battery {
    fn default() -> Self {
        Self::new()
    }
}

impl Battery {
    /// A full battery.
    pub const fn new() -> Self {
        Self {
            consumed_mah: 0.0,
            current_a: IDLE_CURRENT_A,
            last_us: None,
        }
    }

    /// Advance to `now_us` with the rotor speed commands of the last step.
    pub fn update(&mut self, now_us: u64, omega_cmd_rad_s: &[f32; 4]) {
        let motors: f32 = omega_cmd_rad_s
            .iter()
            .map(|w| {
                let f = if w.is_finite() {
                    (w / OMEGA_MAX_RAD_S).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                MOTOR_MAX_CURRENT_A * f * f
            })
            .sum();
        self.current_a = IDLE_CURRENT_A + motors;
        if let Some(t) = self.last_us {
            if now_us > t {
                let dt_h = (now_us - t) as f32 * 1e-6 / 3600.0;
                self.consumed_mah += self.current_a * dt_h * 1000.0;
            }
        }
        self.last_us = Some(now_us);
    }

    /// State for telemetry, for a pack of `capacity_mah` and `cells`.
    pub fn state(&self, capacity_mah: f32, cells: u8) -> BatteryState {
        let cap = capacity_mah.max(1.0);
        let remaining = (1.0 - self.consumed_mah / cap).clamp(0.0, 1.0);
        let cells = cells.max(1);
        let cell_v = CELL_EMPTY_V + (CELL_FULL_V - CELL_EMPTY_V) * remaining;
        BatteryState {
            voltage_v: (cell_v * cells as f32 - SAG_V_PER_A * self.current_a).max(0.0),
            current_a: self.current_a,
            consumed_mah: self.consumed_mah,
            remaining_pct: remaining * 100.0,
            cells,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_full_throttle_for_an_hour_drains_sixty_amp_hours() {
        let mut b = Battery::new();
        let w = [OMEGA_MAX_RAD_S; 4];
        b.update(0, &w);
        b.update(3_600_000_000, &w);
        let s = b.state(100_000.0, 4);
        assert!((s.consumed_mah - 60_500.0).abs() < 10.0, "{s:?}");
        assert!((s.remaining_pct - 39.5).abs() < 0.1);
        let empty = b.state(5000.0, 4);
        assert_eq!(empty.remaining_pct, 0.0);
        assert!((empty.voltage_v - (14.0 - 0.605)).abs() < 1e-3, "{empty:?}");
    }
}
