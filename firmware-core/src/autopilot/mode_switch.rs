//! The one mode funnel, [`Autopilot::change`]: every mode change, arming and disarming (commands,
//! failsafes, the mission's end, the navigator's events) goes through it. It applies the change
//! to the mode-and-arming state (which says it in a STATUSTEXT), pauses the mission on leaving
//! Mission, starts, keeps or stops the navigator's task, and sends a HEARTBEAT at once. Also
//! here: the task each mode starts with, and the navigator's events that end a mode (takeoff
//! done, landed).

use super::flight_mode::FlightMode;
use super::mode_arming::{Change, TaskAction};
use super::navigator::{NavEvent, Task};
use super::Autopilot;

impl Autopilot {
    /// The one mode funnel.
    pub(super) fn change(&mut self, change: Change) {
        let t = self.modes.apply(change, &mut self.tx);
        if t.left_mission() {
            self.mission.pause();
        }
        if t.new_task_in_new_mode() {
            self.failsafes.on_new_mode();
        }
        if t.armed_now {
            self.fc.reset();
        }
        match t.task {
            TaskAction::Start => self.start_task(t.to),
            TaskAction::Keep => {}
            TaskAction::Stop => self.guidance.stop(),
        }
        self.telemetry.heartbeat_now(self.vehicle.now_us);
    }

    /// Start the navigator task of `mode` (nothing moves while disarmed).
    fn start_task(&mut self, mode: FlightMode) {
        self.mission.forget_hold();
        if mode == FlightMode::Offboard {
            self.offboard.enter(self.link.now_us());
        }
        if !self.modes.armed() {
            self.guidance.set_task(Task::Idle);
            return;
        }
        let sit = self.situation();
        let fb = sit.feedback();
        let pos = fb.position_enu_m;
        let yaw = fb.euler_rad[2];
        let task = match mode {
            // Offboard holds until the next setpoint arrives.
            FlightMode::Hold | FlightMode::Offboard => sit.hold_here(),
            FlightMode::Mission => {
                self.mission.enter(self.vehicle.now_us);
                sit.hold_here()
            }
            FlightMode::Rtl => sit.rtl_task_to(self.settings.nav(), self.rtl_goal()),
            FlightMode::Land => Task::Land {
                xy: [pos[0], pos[1]],
                yaw_rad: yaw,
            },
            FlightMode::Takeoff => Task::Takeoff {
                xy: [pos[0], pos[1]],
                altitude_m: self.guidance.take_takeoff_alt(self.settings.nav()),
                yaw_rad: yaw,
            },
        };
        self.guidance.set_task(task);
    }

    /// A navigator event in the current mode: a takeoff done holds at its altitude, a landing
    /// or return settled at the surface disarms.
    pub(super) fn on_nav_event(&mut self, e: NavEvent) {
        match (self.modes.mode(), e) {
            (FlightMode::Takeoff, NavEvent::TakeoffDone) => {
                let task = self.guidance.task();
                self.change(Change::Mode(FlightMode::Hold, "takeoff complete"));
                if let Task::Takeoff {
                    xy,
                    altitude_m,
                    yaw_rad,
                } = task
                {
                    self.guidance.set_task(Task::Goto {
                        target_enu_m: [xy[0], xy[1], altitude_m],
                        yaw_rad,
                        speed_m_s: None,
                    });
                }
            }
            (FlightMode::Land | FlightMode::Rtl, NavEvent::AtSurface) => {
                self.change(Change::Disarm("landed on the surface"));
            }
            _ => {}
        }
    }
}
