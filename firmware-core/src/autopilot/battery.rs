//! A simple battery model for telemetry (not from the paper, which has none): each motor draws
//! `MOTOR_MAX_CURRENT_A (Omega_cmd / Omega_max)^2`, the electronics `IDLE_CURRENT_A`; the charge
//! used integrates the current; the pack voltage falls linearly from 4.2 V to 3.5 V per cell with
//! the charge left, minus a small sag under load. As PX4's simulated battery, it never drains
//! below SIM_BAT_MIN_PCT (default 50 %, so a SITL left up all day stays armable), and
//! SIM_BAT_RESET refills it. The pre-arm check (COM_ARM_BAT) and the battery failsafe
//! (BAT_*_THR, COM_LOW_BAT_ACT: `failsafe.rs`) read its charge.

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

    /// Advance to `now_us` with the rotor speed commands of the last step, for a pack of
    /// `capacity_mah` that does not drain below `floor_pct` (a floor raised above the charge
    /// lifts the charge to it, as PX4's SIM_BAT_MIN_PCT does).
    pub fn update(
        &mut self,
        now_us: u64,
        omega_cmd_rad_s: &[f32; 4],
        capacity_mah: f32,
        floor_pct: f32,
    ) {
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
        let floor = floor_pct.clamp(0.0, 100.0) / 100.0;
        self.consumed_mah = self.consumed_mah.min(capacity_mah.max(1.0) * (1.0 - floor));
        self.last_us = Some(now_us);
    }

    /// Refill: no charge used (SIM_BAT_RESET).
    pub fn reset(&mut self) {
        self.consumed_mah = 0.0;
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

/// PX4's battery warning levels, from the charge fraction and BAT_LOW_THR, BAT_CRIT_THR,
/// BAT_EMERGEN_THR.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Above BAT_LOW_THR.
    #[default]
    Ok,
    /// At or below BAT_LOW_THR.
    Low,
    /// At or below BAT_CRIT_THR.
    Critical,
    /// At or below BAT_EMERGEN_THR.
    Emergency,
}

impl Level {
    /// The level of `charge` (0..1) with thresholds [low, critical, emergency].
    pub fn of(charge: f32, thresholds: &[f32; 3]) -> Self {
        let [low, critical, emergency] = *thresholds;
        if charge <= emergency {
            Level::Emergency
        } else if charge <= critical {
            Level::Critical
        } else if charge <= low {
            Level::Low
        } else {
            Level::Ok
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
        b.update(0, &w, 100_000.0, 0.0);
        b.update(3_600_000_000, &w, 100_000.0, 0.0);
        let s = b.state(100_000.0, 4);
        assert!((s.consumed_mah - 60_500.0).abs() < 10.0, "{s:?}");
        assert!((s.remaining_pct - 39.5).abs() < 0.1);
        let empty = b.state(5000.0, 4);
        assert_eq!(empty.remaining_pct, 0.0);
        assert!((empty.voltage_v - (14.0 - 0.605)).abs() < 1e-3, "{empty:?}");
    }

    #[test]
    fn test_floor_stops_the_drain_and_reset_refills() {
        // GIVEN a 5000 mAh pack at full throttle with the default floor of 50 %
        let mut b = Battery::new();
        let w = [OMEGA_MAX_RAD_S; 4];
        b.update(0, &w, 5000.0, 50.0);
        // WHEN an hour passes (60 Ah drawn)
        b.update(3_600_000_000, &w, 5000.0, 50.0);
        // THEN it stops at the floor
        assert_eq!(b.state(5000.0, 4).remaining_pct, 50.0);
        // AND a floor raised above the charge lifts it; one lowered lets it drain again
        b.update(3_600_000_001, &w, 5000.0, 80.0);
        assert!((b.state(5000.0, 4).remaining_pct - 80.0).abs() < 1e-3);
        b.update(3_700_000_000, &w, 5000.0, 0.0);
        assert!(b.state(5000.0, 4).remaining_pct < 80.0);
        // AND a reset refills it
        b.reset();
        assert_eq!(b.state(5000.0, 4).remaining_pct, 100.0);
    }

    #[test]
    fn test_levels_follow_the_thresholds() {
        let t = [0.15, 0.07, 0.05];
        assert_eq!(Level::of(0.5, &t), Level::Ok);
        assert_eq!(Level::of(0.15, &t), Level::Low);
        assert_eq!(Level::of(0.06, &t), Level::Critical);
        assert_eq!(Level::of(0.05, &t), Level::Emergency);
        assert_eq!(Level::of(0.0, &t), Level::Emergency);
        assert!(Level::Emergency > Level::Critical && Level::Low > Level::Ok);
    }
}
