//! Guidance: the navigator and what it is told besides its task (home, the DO_CHANGE_SPEED
//! override, the altitude a TAKEOFF command asked for), its last output (motors wanted, what the
//! vehicle is doing), and the tasks a situation calls for ([`Situation::hold_here`],
//! [`Situation::rtl_task`]) and the limits every target is checked against ([`check_target`]).
//! Home is the return point of RTL and of a mission's RTL item, on the water surface: it starts
//! at the boot position (the local origin) and DO_SET_HOME moves it; the origin never moves.

use super::mode_arming::at_surface;
use super::navigator::{
    clamp_to_side, heading_for_water, water_side, Activity, Crossing, NavEvent, Navigator,
    RtlPhase, Task,
};
use crate::feedback::Feedback;
use crate::flight::{MediumMode, Setpoint};
use crate::link::outbox::Outbox;
use crate::link::text::Text;
use crate::params::nav::NavConfig;
use crate::text;
use mavlink::dialects::common::MavSeverity;

/// The navigator and its inputs besides the feedback.
#[derive(Clone, Debug)]
pub(super) struct Guidance {
    navigator: Navigator,
    /// Home, local ENU [m] (z = 0, the surface).
    home_enu_m: [f32; 3],
    /// DO_CHANGE_SPEED [m/s]; None: NAV_CRUISE_SPD / NAV_WATER_SPD.
    speed_override_m_s: Option<f32>,
    /// The altitude a TAKEOFF command asked for, until a takeoff task starts [m].
    takeoff_alt_m: Option<f32>,
    /// Armed and the navigator wants the motors (last step; off at once on disarming).
    motors_on: bool,
    /// What the vehicle is doing (last step), for EXTENDED_SYS_STATE.
    activity: Activity,
}

impl Guidance {
    /// Idle at home on the surface.
    pub(super) fn new() -> Self {
        Self {
            navigator: Navigator::new(),
            home_enu_m: [0.0; 3],
            speed_override_m_s: None,
            takeoff_alt_m: None,
            motors_on: false,
            activity: Activity::OnSurface,
        }
    }

    /// The navigator's task.
    pub(super) fn task(&self) -> Task {
        self.navigator.task()
    }

    /// Start a task (see [`Navigator::set_task`]).
    pub(super) fn set_task(&mut self, task: Task) {
        self.navigator.set_task(task);
    }

    /// Change the target of the task in progress (see [`Navigator::update_task`]).
    pub(super) fn update_task(&mut self, task: Task) {
        self.navigator.update_task(task);
    }

    /// Motors off and no task (disarmed).
    pub(super) fn stop(&mut self) {
        self.motors_on = false;
        self.navigator.set_task(Task::Idle);
    }

    /// Setpoint of the last step.
    pub(super) fn last_setpoint(&self) -> Option<Setpoint> {
        self.navigator.last_setpoint()
    }

    /// Motors allowed to run (armed and wanted by the navigator).
    pub(super) fn motors_on(&self) -> bool {
        self.motors_on
    }

    /// What the vehicle is doing.
    pub(super) fn activity(&self) -> Activity {
        self.activity
    }

    /// Home, local ENU [m].
    pub(super) fn home_enu_m(&self) -> [f32; 3] {
        self.home_enu_m
    }

    /// Move home to `home_enu_m` (already checked against the limits; z is the surface).
    pub(super) fn set_home(&mut self, home_enu_m: [f32; 3], tx: &mut Outbox) {
        self.home_enu_m = [home_enu_m[0], home_enu_m[1], 0.0];
        tx.statustext(
            MavSeverity::MAV_SEVERITY_INFO,
            text!(
                "Home set at E {:.1} N {:.1} m",
                home_enu_m[0],
                home_enu_m[1]
            ),
        );
    }

    /// DO_CHANGE_SPEED [m/s], if set.
    pub(super) fn speed_override_m_s(&self) -> Option<f32> {
        self.speed_override_m_s
    }

    /// Set (or clear) the speed override; it applies to the leg being flown at once.
    pub(super) fn set_speed_override(&mut self, speed_m_s: Option<f32>) {
        self.speed_override_m_s = speed_m_s;
        if let Task::Goto {
            target_enu_m,
            yaw_rad,
            ..
        } = self.navigator.task()
        {
            self.navigator.update_task(Task::Goto {
                target_enu_m,
                yaw_rad,
                speed_m_s: self.speed_override_m_s,
            });
        }
    }

    /// A TAKEOFF command's altitude [m], for the next takeoff task.
    pub(super) fn request_takeoff_alt(&mut self, altitude_m: f32) {
        self.takeoff_alt_m = Some(altitude_m);
    }

    /// The altitude the next takeoff climbs to: the one commanded (used up), or NAV_TAKEOFF_ALT.
    pub(super) fn take_takeoff_alt(&mut self, cfg: &NavConfig) -> f32 {
        self.takeoff_alt_m.take().unwrap_or(cfg.takeoff_alt_m)
    }

    /// One navigator step: the setpoint and whether a task finished. Records whether the
    /// motors may run (`armed` and wanted) and what the vehicle is doing.
    pub(super) fn step(
        &mut self,
        now_us: u64,
        fb: &Feedback,
        medium: MediumMode,
        cfg: &NavConfig,
        crossing: &Crossing,
        armed: bool,
    ) -> (Setpoint, Option<NavEvent>) {
        let out = self
            .navigator
            .update(now_us, fb, medium, cfg, crossing, self.home_enu_m);
        self.motors_on = armed && out.motors;
        self.activity = if armed {
            out.activity
        } else {
            Activity::OnSurface
        };
        (out.setpoint, out.event)
    }

    /// The situation the task builders read, with the vehicle's `fb` (None before the first
    /// step), the flight controller's `medium` and `armed`.
    pub(super) fn situation(
        &self,
        fb: Option<Feedback>,
        medium: MediumMode,
        armed: bool,
    ) -> Situation {
        Situation {
            fb,
            medium,
            armed,
            motors_on: self.motors_on,
            home_enu_m: self.home_enu_m,
            speed_m_s: self.speed_override_m_s,
        }
    }
}

/// Where the vehicle is and how it flies now: what the task builders read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Situation {
    /// The last feedback (None before the first step).
    pub(super) fb: Option<Feedback>,
    /// The flight controller's medium mode.
    pub(super) medium: MediumMode,
    /// Armed.
    pub(super) armed: bool,
    /// Motors running.
    pub(super) motors_on: bool,
    /// Home, local ENU [m].
    pub(super) home_enu_m: [f32; 3],
    /// Speed override [m/s].
    pub(super) speed_m_s: Option<f32>,
}

impl Situation {
    /// The last feedback (at rest before the first step).
    pub(super) fn feedback(&self) -> Feedback {
        self.fb.unwrap_or(Feedback::at_rest())
    }

    /// Near the surface, slow, not crossing.
    pub(super) fn at_surface(&self) -> bool {
        at_surface(self.fb.as_ref(), self.medium)
    }

    /// Hold where the vehicle is: idle if it floats at the surface with the motors off (stopped,
    /// or idled by the SURFACE fallback of a failed crossing, which leaves it floating in the
    /// layer), otherwise hover (or hold depth) on the side of the surface it is on.
    pub(super) fn hold_here(&self) -> Task {
        let fb = self.feedback();
        let floating = self.medium == MediumMode::Surface || (!self.motors_on && self.at_surface());
        if !self.armed || floating {
            return Task::Idle;
        }
        Task::Goto {
            target_enu_m: clamp_to_side(fb.position_enu_m, self.bound_for_water()),
            yaw_rad: fb.euler_rad[2],
            speed_m_s: self.speed_m_s,
        }
    }

    /// The side of the surface a hold keeps: where the vehicle is, or, mid-crossing, where the
    /// crossing is going (so a hold never turns a half-done flip around).
    fn bound_for_water(&self) -> bool {
        heading_for_water(self.medium, &self.feedback())
    }

    /// The RTL task home from where the vehicle is (see [`Self::rtl_task_to`]).
    pub(super) fn rtl_task(&self, cfg: &NavConfig) -> Task {
        self.rtl_task_to(cfg, None)
    }

    /// The RTL task from where the vehicle is to `goal_enu_m` (a rally point; None: home):
    /// out of the water and up to NAV_RTL_ALT first, or straight down (or to the rally point's
    /// altitude) when already above the goal.
    pub(super) fn rtl_task_to(&self, cfg: &NavConfig, goal_enu_m: Option<[f32; 3]>) -> Task {
        let fb = self.feedback();
        let pos = fb.position_enu_m;
        let yaw = fb.euler_rad[2];
        let under = water_side(self.medium) || pos[2] < 0.0;
        let goal = goal_enu_m.unwrap_or(self.home_enu_m);
        let dx = pos[0] - goal[0];
        let dy = pos[1] - goal[1];
        let near_home = libm::sqrtf(dx * dx + dy * dy) <= 2.0 * cfg.acceptance_radius_m;
        let phase = if !under && near_home {
            RtlPhase::Descend
        } else {
            let alt_m = if under {
                cfg.rtl_alt_m
            } else {
                cfg.rtl_alt_m.max(pos[2])
            };
            RtlPhase::Climb {
                xy: [pos[0], pos[1]],
                alt_m,
            }
        };
        Task::Rtl {
            phase,
            yaw_rad: yaw,
            goal_enu_m,
        }
    }
}

/// Whether a target respects MIS_MAX_DEPTH, MIS_CEILING and MIS_MAX_DIST (commands, offboard).
pub(super) fn check_target(p: [f32; 3], cfg: &NavConfig) -> Result<(), Text> {
    if !p.iter().all(|v| v.is_finite()) {
        return Err(Text::of("target not finite"));
    }
    if -p[2] > cfg.max_depth_m {
        return Err(text!(
            "depth {:.1} m beyond MIS_MAX_DEPTH {:.1}",
            -p[2],
            cfg.max_depth_m
        ));
    }
    if p[2] > cfg.ceiling_m {
        return Err(text!(
            "altitude {:.1} m above MIS_CEILING {:.1}",
            p[2],
            cfg.ceiling_m
        ));
    }
    let d = libm::sqrtf(p[0] * p[0] + p[1] * p[1]);
    if d > cfg.max_distance_m {
        return Err(text!(
            "{:.0} m from origin, beyond MIS_MAX_DIST {:.0}",
            d,
            cfg.max_distance_m
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamStore;

    fn cfg() -> NavConfig {
        NavConfig::from_params(&ParamStore::new())
    }

    fn at(p: [f32; 3], medium: MediumMode, motors_on: bool) -> Situation {
        Situation {
            fb: Some(Feedback {
                position_enu_m: p,
                ..Feedback::at_rest()
            }),
            medium,
            armed: true,
            motors_on,
            home_enu_m: [0.0; 3],
            speed_m_s: None,
        }
    }

    #[test]
    fn test_armed_hovering_hold_here_keeps_the_point() {
        // GIVEN armed, hovering 2 m up
        let s = at([1.0, 2.0, 2.0], MediumMode::Air, true);
        // THEN a hold keeps that point
        assert_eq!(
            s.hold_here(),
            Task::Goto {
                target_enu_m: [1.0, 2.0, 2.0],
                yaw_rad: 0.0,
                speed_m_s: None
            }
        );
    }

    #[test]
    fn test_floating_or_disarmed_hold_here_idles() {
        // GIVEN armed, motors off, at the surface: THEN idle
        assert_eq!(
            at([0.0, 0.0, -0.05], MediumMode::Air, false).hold_here(),
            Task::Idle
        );
        // GIVEN the SURFACE fallback: THEN idle, wherever
        assert_eq!(
            at([0.0, 0.0, 0.2], MediumMode::Surface, true).hold_here(),
            Task::Idle
        );
        // GIVEN disarmed: THEN idle
        let s = Situation {
            armed: false,
            ..at([0.0, 0.0, 3.0], MediumMode::Air, true)
        };
        assert_eq!(s.hold_here(), Task::Idle);
    }

    #[test]
    fn test_mid_flip_into_water_hold_here_stays_on_the_water_side() {
        // GIVEN flipping into the water just above the surface
        let s = at([0.0, 0.0, 0.1], MediumMode::EntryFlip, true);
        // THEN the hold point is below the surface (the flip is not turned around)
        match s.hold_here() {
            Task::Goto { target_enu_m, .. } => assert!(target_enu_m[2] < 0.0),
            t => panic!("{t:?}"),
        }
    }

    #[test]
    fn test_underwater_or_above_home_rtl_task_phase() {
        let c = cfg();
        // GIVEN underwater away from home: THEN climb to NAV_RTL_ALT first
        match at([5.0, 0.0, -2.0], MediumMode::Water, true).rtl_task(&c) {
            Task::Rtl {
                phase: RtlPhase::Climb { alt_m, .. },
                ..
            } => assert_eq!(alt_m, c.rtl_alt_m),
            t => panic!("{t:?}"),
        }
        // GIVEN in the air above home: THEN straight down
        assert!(matches!(
            at([0.1, 0.0, 3.0], MediumMode::Air, true).rtl_task(&c),
            Task::Rtl {
                phase: RtlPhase::Descend,
                ..
            }
        ));
    }

    #[test]
    fn test_goto_in_progress_speed_override_applies_at_once() {
        // GIVEN a Goto being flown
        let mut g = Guidance::new();
        g.set_task(Task::Goto {
            target_enu_m: [3.0, 0.0, 2.0],
            yaw_rad: 0.0,
            speed_m_s: None,
        });
        // WHEN DO_CHANGE_SPEED sets 2 m/s
        g.set_speed_override(Some(2.0));
        // THEN the leg flies at 2 m/s
        assert!(matches!(
            g.task(),
            Task::Goto {
                speed_m_s: Some(s),
                ..
            } if s == 2.0
        ));
    }

    #[test]
    fn test_takeoff_commanded_altitude_used_once() {
        let c = cfg();
        let mut g = Guidance::new();
        g.request_takeoff_alt(7.0);
        assert_eq!(g.take_takeoff_alt(&c), 7.0);
        assert_eq!(g.take_takeoff_alt(&c), c.takeoff_alt_m);
    }

    #[test]
    fn test_limits_check_target_names_the_limit() {
        let c = cfg();
        assert_eq!(check_target([1.0, 1.0, 1.0], &c), Ok(()));
        assert!(check_target([0.0, 0.0, -50.0], &c)
            .unwrap_err()
            .as_str()
            .starts_with("depth 50.0 m beyond MIS_MAX_DEPTH"));
        assert!(check_target([0.0, 0.0, 90.0], &c)
            .unwrap_err()
            .as_str()
            .contains("MIS_CEILING"));
        assert!(check_target([5000.0, 0.0, 1.0], &c)
            .unwrap_err()
            .as_str()
            .contains("MIS_MAX_DIST"));
        assert_eq!(
            check_target([f32::NAN, 0.0, 0.0], &c).unwrap_err().as_str(),
            "target not finite"
        );
    }
}
