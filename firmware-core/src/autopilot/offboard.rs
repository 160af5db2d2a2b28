//! Offboard setpoints: SET_POSITION_TARGET_LOCAL_NED and SET_POSITION_TARGET_GLOBAL_INT, decoded
//! into local ENU by [`crate::link::setpoint`], become a navigator [`Task`] (position target with
//! optional velocity feed-forward, or a pure velocity). They are followed in Offboard mode; the
//! latest one is remembered so switching to Offboard uses it at once.

use super::flight_mode::FlightMode;
use super::navigator::Task;
use super::Autopilot;
use crate::link::setpoint::{self, Setpoint};
use crate::link::text::Text;
use crate::text;
use mavlink::dialects::common::*;

impl Autopilot {
    pub(super) fn on_local_setpoint(
        &mut self,
        link_now: u64,
        sp: &SET_POSITION_TARGET_LOCAL_NED_DATA,
    ) {
        let fb = self.feedback();
        let decoded = setpoint::from_local_ned(sp, fb.position_enu_m, fb.euler_rad);
        self.on_setpoint(link_now, decoded);
    }

    pub(super) fn on_global_setpoint(
        &mut self,
        link_now: u64,
        sp: &SET_POSITION_TARGET_GLOBAL_INT_DATA,
    ) {
        let decoded = setpoint::from_global_int(sp, &self.origin);
        self.on_setpoint(link_now, decoded);
    }

    fn on_setpoint(&mut self, link_now: u64, decoded: Result<Setpoint, Text>) {
        match decoded {
            Ok(sp) => self.apply_setpoint(link_now, &sp),
            Err(why) => self.tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, why),
        }
    }

    /// Check a setpoint against the limits, remember it, and follow it in Offboard mode.
    fn apply_setpoint(&mut self, link_now: u64, sp: &Setpoint) {
        let yaw_rad = match (sp.yaw_rad, self.navigator.task()) {
            (Some(y), _) => y,
            (None, Task::Goto { yaw_rad, .. }) | (None, Task::Velocity { yaw_rad, .. }) => yaw_rad,
            (None, _) => self.yaw_now(),
        };
        let task = match (sp.position_enu_m, sp.velocity_enu_m_s) {
            (Some(p), _) => {
                if let Err(why) = self.check_target(p) {
                    self.tx.statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        text!("Offboard target refused: {}", why.as_str()),
                    );
                    return;
                }
                Task::Goto {
                    target_enu_m: p,
                    yaw_rad,
                    speed_m_s: self.speed_override_m_s,
                }
            }
            (None, Some(v)) => Task::Velocity {
                velocity_enu_m_s: v,
                yaw_rad,
            },
            (None, None) => return,
        };
        self.offboard.last_setpoint_us = Some(link_now);
        self.offboard.last_task = Some(task);
        if self.mode == FlightMode::Offboard && self.armed {
            self.navigator.update_task(task);
        }
    }
}
