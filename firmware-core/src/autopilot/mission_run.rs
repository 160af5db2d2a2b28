//! The mission glue: in Mission mode the mission service's sequencer says what to do now
//! ([`NavCommand`]), which becomes a navigator task; its events become MISSION_ITEM_REACHED,
//! MISSION_CURRENT and STATUSTEXT, and its completion ends the mode (disarm at the surface,
//! finish a final landing or return in its own mode, or hold).

use super::flight_mode::FlightMode;
use super::navigator::Task;
use super::Autopilot;
use crate::feedback::Feedback;
use crate::mission::{MissionEvent, NavCommand};

impl Autopilot {
    pub(super) fn run_mission(&mut self, fb: &Feedback) {
        let cmd = self
            .mission
            .update(self.now_us, fb.position_enu_m, self.home_enu_m);
        let yaw_now = fb.euler_rad[2];
        let current_yaw = match self.navigator.task() {
            Task::Goto { yaw_rad, .. } => yaw_rad,
            _ => yaw_now,
        };
        let task = self.navigator.task();
        match cmd {
            NavCommand::Goto {
                position_enu_m,
                speed_m_s,
                yaw_rad,
            } => {
                self.mission_hold = None;
                self.navigator.update_task(Task::Goto {
                    target_enu_m: position_enu_m,
                    yaw_rad: yaw_rad.unwrap_or(current_yaw),
                    speed_m_s: speed_m_s.or(self.speed_override_m_s),
                });
            }
            NavCommand::Takeoff { altitude_m } => {
                self.mission_hold = None;
                if !matches!(task, Task::Takeoff { altitude_m: a, .. } if a == altitude_m) {
                    let p = fb.position_enu_m;
                    self.navigator.set_task(Task::Takeoff {
                        xy: [p[0], p[1]],
                        altitude_m,
                        yaw_rad: yaw_now,
                    });
                }
            }
            NavCommand::Land => {
                self.mission_hold = None;
                if !matches!(task, Task::Land { .. }) {
                    let p = fb.position_enu_m;
                    self.navigator.set_task(Task::Land {
                        xy: [p[0], p[1]],
                        yaw_rad: yaw_now,
                    });
                }
            }
            NavCommand::ReturnToLaunch => {
                self.mission_hold = None;
                if !matches!(task, Task::Rtl { .. }) {
                    let t = self.rtl_task();
                    self.navigator.set_task(t);
                }
            }
            // The last item done: a landing or return in progress finishes (see
            // drain_mission_events), anything else holds.
            NavCommand::Done if matches!(task, Task::Land { .. } | Task::Rtl { .. }) => {}
            NavCommand::Hold | NavCommand::Done => {
                if self.mission_hold.is_none() {
                    let t = self.hold_here();
                    self.mission_hold = Some(match t {
                        Task::Goto { target_enu_m, .. } => target_enu_m,
                        _ => fb.position_enu_m,
                    });
                    self.navigator.set_task(t);
                }
            }
        }
    }

    pub(super) fn drain_mission_events(&mut self) {
        while let Some(e) = self.mission.take_event() {
            let tx = &mut self.tx;
            self.mission.report(&e, &mut |m| tx.send(&m));
            if e == MissionEvent::Complete && self.mode == FlightMode::Mission {
                self.reached_repeats = 0;
                if self.armed && self.at_surface() {
                    self.disarm("mission complete, on the surface");
                } else {
                    // A final landing or return still settling goes on in its own mode, which
                    // disarms at the surface; anything else holds where it ended.
                    match self.navigator.task() {
                        Task::Land { .. } => self
                            .switch_mode_keep_task(FlightMode::Land, "mission complete, landing"),
                        Task::Rtl { .. } => self
                            .switch_mode_keep_task(FlightMode::Rtl, "mission complete, returning"),
                        _ => self.set_mode(FlightMode::Hold, "mission complete"),
                    }
                }
            }
        }
    }
}
