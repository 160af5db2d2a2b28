//! Flight-mode changes: the one funnel every mode change goes through (STATUSTEXT, HEARTBEAT at
//! once, the mission paused on leaving Mission), the navigator task each mode starts with, and
//! the navigator's events that end a mode (takeoff done, landed).

use super::flight_mode::FlightMode;
use super::navigator::{clamp_to_side, NavEvent, Task};
use super::Autopilot;
use crate::flight::MediumMode;
use crate::text;
use mavlink::dialects::common::*;

impl Autopilot {
    /// The one mode funnel: switches, reports, and starts the mode's task.
    pub(super) fn set_mode(&mut self, mode: FlightMode, why: &str) {
        let prev = self.mode;
        if prev == FlightMode::Mission && mode != FlightMode::Mission {
            self.mission.pause();
        }
        self.mode = mode;
        if prev != mode {
            self.cross_failures = 0;
            self.tx.statustext(
                MavSeverity::MAV_SEVERITY_INFO,
                text!("Mode {}: {}", mode, why),
            );
        }
        self.enter_mode(mode);
        self.send_heartbeat_now();
    }

    /// Change the mode but keep the navigator's task (a mission's last landing continues).
    pub(super) fn switch_mode_keep_task(&mut self, mode: FlightMode, why: &str) {
        if self.mode == FlightMode::Mission && mode != FlightMode::Mission {
            self.mission.pause();
        }
        if self.mode != mode {
            self.mode = mode;
            self.tx.statustext(
                MavSeverity::MAV_SEVERITY_INFO,
                text!("Mode {}: {}", mode, why),
            );
        }
        self.send_heartbeat_now();
    }

    /// Start the navigator task of `mode` (nothing moves while disarmed).
    pub(super) fn enter_mode(&mut self, mode: FlightMode) {
        self.mission_hold = None;
        if mode == FlightMode::Offboard {
            let now = self.now_us;
            self.offboard.entered_us = self.link_us(now);
            self.offboard.last_setpoint_us = None;
        }
        if !self.armed {
            self.navigator.set_task(Task::Idle);
            return;
        }
        let fb = self.feedback();
        let pos = fb.position_enu_m;
        let yaw = fb.euler_rad[2];
        let task = match mode {
            FlightMode::Hold => self.hold_here(),
            FlightMode::Mission => {
                let ex = self.mission.executor();
                let from = match ex.state() {
                    crate::mission::ExecState::Complete => 0,
                    _ => ex.current_seq(),
                };
                self.mission.start(self.now_us, from);
                self.hold_here()
            }
            FlightMode::Rtl => self.rtl_task(),
            FlightMode::Land => Task::Land {
                xy: [pos[0], pos[1]],
                yaw_rad: yaw,
            },
            FlightMode::Takeoff => Task::Takeoff {
                xy: [pos[0], pos[1]],
                altitude_m: self
                    .pending_takeoff_alt_m
                    .take()
                    .unwrap_or(self.nav_cfg.takeoff_alt_m),
                yaw_rad: yaw,
            },
            FlightMode::Offboard => match self.offboard.last_task {
                Some(t) if self.offboard.last_setpoint_us.is_some() => t,
                _ => self.hold_here(),
            },
        };
        self.navigator.set_task(task);
    }

    /// Hold where the vehicle is: idle if it floats at the surface with the motors off (stopped,
    /// or idled by the SURFACE fallback of a failed crossing, which leaves it floating in the
    /// layer), otherwise hover (or hold depth) on the side of the surface it is on.
    pub(super) fn hold_here(&self) -> Task {
        let fb = self.feedback();
        let floating =
            self.fc.medium() == MediumMode::Surface || (!self.motors_on && self.at_surface());
        if !self.armed || floating {
            return Task::Idle;
        }
        Task::Goto {
            target_enu_m: clamp_to_side(fb.position_enu_m, self.bound_for_water()),
            yaw_rad: fb.euler_rad[2],
            speed_m_s: self.speed_override_m_s,
        }
    }

    /// The side of the surface a hold keeps: where the vehicle is, or, mid-crossing, where the
    /// crossing is going (so a hold never turns a half-done flip around).
    pub(super) fn bound_for_water(&self) -> bool {
        use MediumMode as M;
        match self.fc.medium() {
            M::Water | M::EntryFlip | M::EntryDive => true,
            M::Air | M::EntryDecel | M::ExitFlip | M::ExitAccel => false,
            // (hold_here floats instead; kept for completeness)
            M::Surface => self.feedback().arm_angle_rad > core::f32::consts::FRAC_PI_2,
        }
    }

    pub(super) fn on_nav_event(&mut self, e: NavEvent) {
        match (self.mode, e) {
            (FlightMode::Takeoff, NavEvent::TakeoffDone) => {
                let task = self.navigator.task();
                self.set_mode(FlightMode::Hold, "takeoff complete");
                if let Task::Takeoff {
                    xy,
                    altitude_m,
                    yaw_rad,
                } = task
                {
                    self.navigator.set_task(Task::Goto {
                        target_enu_m: [xy[0], xy[1], altitude_m],
                        yaw_rad,
                        speed_m_s: None,
                    });
                }
            }
            (FlightMode::Land | FlightMode::Rtl, NavEvent::AtSurface) => {
                self.disarm("landed on the surface");
            }
            _ => {}
        }
    }
}
