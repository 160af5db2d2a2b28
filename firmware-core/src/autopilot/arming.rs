//! Arming and disarming: the pre-arm checks (their first failure is the STATUSTEXT and clears
//! SYS_STATUS PREARM_CHECK health), and what "at the surface" means for disarming and idling.

use super::flight_mode::FlightMode;
use super::navigator::Task;
use super::Autopilot;
use crate::link::text::Text;
use crate::text;
use mavlink::dialects::common::*;

/// A vehicle this close to the surface [m] and this slow [m/s] counts as at the surface (may
/// disarm, may idle its motors).
const AT_SURFACE_ALT_M: f32 = 0.3;
const AT_SURFACE_SPEED_M_S: f32 = 0.3;

impl Autopilot {
    /// Near the surface and slow: may disarm, may idle.
    pub(super) fn at_surface(&self) -> bool {
        let Some(fb) = self.fb else { return true };
        let v = fb.velocity_enu_m_s;
        let speed = libm::sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        libm::fabsf(fb.altitude_m()) <= AT_SURFACE_ALT_M
            && speed <= AT_SURFACE_SPEED_M_S
            && !self.fc.medium().is_critical()
    }

    /// Pre-arm checks; the reason of the first one that fails.
    pub(super) fn prearm_check(&self) -> Result<(), Text> {
        let Some(fb) = self.fb else {
            return Err(Text::of("no position yet"));
        };
        let finite = fb
            .position_enu_m
            .iter()
            .chain(fb.velocity_enu_m_s.iter())
            .chain(fb.euler_rad.iter())
            .all(|v| v.is_finite())
            && fb.arm_angle_rad.is_finite();
        if !finite {
            return Err(Text::of("state not valid"));
        }
        let tilt = libm::fabsf(fb.euler_rad[0]).max(libm::fabsf(fb.euler_rad[1]));
        if tilt > self.nav_cfg.arm_max_tilt_rad {
            return Err(text!(
                "tilt {:.0} deg above COM_ARM_TILT {:.0}",
                tilt.to_degrees(),
                self.nav_cfg.arm_max_tilt_rad.to_degrees()
            ));
        }
        let arm = fb.arm_angle_rad;
        if libm::fabsf(arm) > 0.1 && libm::fabsf(arm - core::f32::consts::PI) > 0.1 {
            return Err(Text::of("arms mid-flip"));
        }
        let depth = -fb.altitude_m();
        if depth > self.nav_cfg.max_depth_m {
            return Err(text!(
                "depth {:.1} m beyond MIS_MAX_DEPTH {:.1}",
                depth,
                self.nav_cfg.max_depth_m
            ));
        }
        let bat = self.battery.state(
            self.nav_cfg.battery_capacity_mah,
            self.nav_cfg.battery_cells,
        );
        if bat.remaining_pct < self.nav_cfg.arm_min_battery_pct {
            return Err(text!(
                "battery {:.0}% below COM_ARM_BAT {:.0}%",
                bat.remaining_pct,
                self.nav_cfg.arm_min_battery_pct
            ));
        }
        Ok(())
    }

    /// Arm (the checks were done by the caller) and start the current mode's task.
    pub(super) fn arm(&mut self) {
        self.armed = true;
        self.fc.reset();
        self.tx
            .statustext(MavSeverity::MAV_SEVERITY_INFO, Text::of("Armed"));
        let mode = self.mode;
        self.enter_mode(mode);
        self.send_heartbeat_now();
    }

    /// Disarm: motors off, Hold, a STATUSTEXT saying why.
    pub(super) fn disarm(&mut self, why: &str) {
        self.armed = false;
        self.motors_on = false;
        self.navigator.set_task(Task::Idle);
        if self.mode == FlightMode::Mission {
            self.mission.pause();
        }
        self.mode = FlightMode::Hold;
        self.tx
            .statustext(MavSeverity::MAV_SEVERITY_INFO, text!("Disarmed: {}", why));
        self.send_heartbeat_now();
    }
}
