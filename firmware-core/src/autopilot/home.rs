//! Home: the return point of RTL and of a mission's RTL item, on the water surface. It starts at
//! the boot position (the local origin) and DO_SET_HOME moves it; the origin never moves.

use super::navigator::{water_side, RtlPhase, Task};
use super::Autopilot;
use crate::text;
use mavlink::dialects::common::*;

impl Autopilot {
    /// Home, local ENU [m].
    pub fn home_enu_m(&self) -> [f32; 3] {
        self.home_enu_m
    }

    /// Move home to `home_enu_m` (already checked against the limits; z is the surface).
    pub(super) fn set_home(&mut self, home_enu_m: [f32; 3]) {
        self.home_enu_m = [home_enu_m[0], home_enu_m[1], 0.0];
        self.tx.statustext(
            MavSeverity::MAV_SEVERITY_INFO,
            text!(
                "Home set at E {:.1} N {:.1} m",
                home_enu_m[0],
                home_enu_m[1]
            ),
        );
    }

    /// The RTL task from where the vehicle is: out of the water and up to NAV_RTL_ALT first,
    /// or straight down when already above home.
    pub(super) fn rtl_task(&self) -> Task {
        let fb = self.feedback();
        let pos = fb.position_enu_m;
        let yaw = fb.euler_rad[2];
        let under = water_side(self.fc.medium()) || pos[2] < 0.0;
        let dx = pos[0] - self.home_enu_m[0];
        let dy = pos[1] - self.home_enu_m[1];
        let near_home = libm::sqrtf(dx * dx + dy * dy) <= 2.0 * self.nav_cfg.acceptance_radius_m;
        let phase = if !under && near_home {
            RtlPhase::Descend
        } else {
            let alt_m = if under {
                self.nav_cfg.rtl_alt_m
            } else {
                self.nav_cfg.rtl_alt_m.max(pos[2])
            };
            RtlPhase::Climb {
                xy: [pos[0], pos[1]],
                alt_m,
            }
        };
        Task::Rtl {
            phase,
            yaw_rad: yaw,
        }
    }
}
