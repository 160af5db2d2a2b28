//! The navigator: turns what the vehicle should do now (a [`Task`]: hold, go to, take off,
//! land, return) into the [`Setpoint`] the flight controller tracks each step.
//!
//! Legs on one side of the surface are flown as a moving target that travels at the configured
//! speed along the straight line to the goal (position plus velocity feed-forward), so
//! DO_CHANGE_SPEED and the NAV_*_SPD parameters mean what they say, and that slows down at
//! [`NAV_DECEL_M_S2`] over the end of the leg to arrive at zero speed. A leg whose goal is on the
//! other side of the surface is flown the way the flight controller crosses (one rule for both,
//! [`crate::crossing`]): the target first travels on the vehicle's side, outside the layer, to
//! above (or below) the goal, then, within half the crossing radius, the goal itself is handed to
//! the controller, which slows, flips the arms and moves vertically through the layer; once the
//! vehicle is out on the goal's side the moving target resumes from where the vehicle is.

use crate::feedback::Feedback;
use crate::flight::{MediumMode, Setpoint};
use crate::params::nav::NavConfig;
use libm::{fabsf, sqrtf};

/// Vertical distance to the surface below which landings use the landing speed [m].
const LAND_SLOW_ALT_M: f32 = 1.5;
/// A vehicle this close to the surface [m] ...
const SURFACE_ALT_M: f32 = 0.3;
/// ... and this slow vertically [m/s] is at the surface.
const SURFACE_VZ_M_S: f32 = 0.25;
/// Highest z of a target that must stay underwater [m] (the controller reads z < 0 as water).
const WATER_SIDE_MAX_Z_M: f32 = -0.01;
/// Offboard velocity setpoints are clamped to these [m/s] (horizontal, vertical).
pub(super) const MAX_OFFBOARD_V_M_S: [f32; 2] = [5.0, 3.0];
/// Deceleration of the moving target over the end of a leg, in air and underwater [m/s^2]: the
/// target slows as v = sqrt(2 a d) over the last v^2 / (2 a) of the leg and arrives at zero speed
/// instead of stopping dead (which cost 0.25-0.3 m of overshoot per waypoint). At the default
/// speeds the ramp is 1 m (NAV_CRUISE_SPD 1 m/s) and 0.5 m (NAV_WATER_SPD 0.5 m/s), 2 s each.
/// Far below what the tilt limits allow (g tan(LIM_TILT_A) is several m/s^2): the limit is how
/// fast the controller follows a braking target, slower underwater (closed loop: 0.15 m past the
/// waypoint underwater with 0.5 m/s^2, under 0.1 m with 0.25; 0.03 m in air with 0.5).
pub const NAV_DECEL_M_S2: [f32; 2] = [0.5, 0.25];
/// A moving target this close to its goal [m] is put on it (the last steps of the sqrt ramp
/// would move it by less than f32 resolves at mission distances).
const ARRIVE_SNAP_M: f32 = 1e-3;

/// How the flight controller crosses the surface (its configuration's [`Crossing`] rule, which
/// this navigator plans around).
pub use crate::crossing::Crossing;

/// Phase of a return to launch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RtlPhase {
    /// Climb vertically (out of the water first, if under it) to the return altitude.
    Climb {
        /// Where the climb happens, ENU [m].
        xy: [f32; 2],
        /// Return altitude above the surface [m].
        alt_m: f32,
    },
    /// Fly home at the return altitude.
    Return {
        /// Return altitude above the surface [m].
        alt_m: f32,
    },
    /// Descend to the surface at home.
    Descend,
}

/// What the vehicle should do now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Task {
    /// Motors off: disarmed, or armed and floating at the surface waiting for a task.
    Idle,
    /// Go to a point and stay there.
    Goto {
        /// Goal, ENU [m] (z < 0 underwater).
        target_enu_m: [f32; 3],
        /// Yaw, paper convention [rad].
        yaw_rad: f32,
        /// Horizontal speed override [m/s] (DO_CHANGE_SPEED); None: NAV_CRUISE_SPD/NAV_WATER_SPD.
        speed_m_s: Option<f32>,
    },
    /// Move at a velocity (offboard velocity setpoints).
    Velocity {
        /// Velocity, ENU [m/s].
        velocity_enu_m_s: [f32; 3],
        /// Yaw, paper convention [rad].
        yaw_rad: f32,
    },
    /// Climb vertically to an altitude above the surface.
    Takeoff {
        /// Where, ENU [m].
        xy: [f32; 2],
        /// Altitude above the surface [m].
        altitude_m: f32,
        /// Yaw [rad].
        yaw_rad: f32,
    },
    /// Go to the surface at `xy` (flying there on the vehicle's side first) and settle.
    Land {
        /// Where, ENU [m].
        xy: [f32; 2],
        /// Yaw [rad].
        yaw_rad: f32,
    },
    /// Return to launch: to home (`goal_enu_m` None), landing on the surface there, or to a
    /// rally point, ENU [m]: landing there when it is on the surface (z = 0), otherwise holding
    /// at it, in the air or under water (reached across the surface like any other goal).
    Rtl {
        /// Phase.
        phase: RtlPhase,
        /// Yaw [rad].
        yaw_rad: f32,
        /// The rally point returned to; None: home.
        goal_enu_m: Option<[f32; 3]>,
    },
}

/// What the navigator reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NavEvent {
    /// A takeoff reached its altitude.
    TakeoffDone,
    /// A landing or return settled at the surface (time to disarm).
    AtSurface,
}

/// For EXTENDED_SYS_STATE.landed_state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activity {
    /// Motors off at the surface.
    OnSurface,
    /// Taking off.
    TakingOff,
    /// Landing (last descent or ascent to the surface).
    Landing,
    /// Flying or diving.
    Moving,
}

/// One navigator step's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavOutput {
    /// What the flight controller should track.
    pub setpoint: Setpoint,
    /// Whether the motors should run.
    pub motors: bool,
    /// What the vehicle is doing.
    pub activity: Activity,
    /// Something finished this step.
    pub event: Option<NavEvent>,
}

/// The navigator.
#[derive(Clone, Debug)]
pub struct Navigator {
    task: Task,
    /// The moving target; None while the controller is handed the goal itself (crossing).
    sp_m: Option<[f32; 3]>,
    settled_since_us: Option<u64>,
    last_us: Option<u64>,
    last: Option<Setpoint>,
    /// The task's event was reported (each task reports once).
    reported: bool,
}

impl Default for Navigator {
    fn default() -> Self {
        Self::new()
    }
}

/// `pos` moved to the side of the surface the controller flies in `medium`.
pub fn clamp_to_side(pos: [f32; 3], water_side: bool) -> [f32; 3] {
    let z = if water_side {
        pos[2].min(WATER_SIDE_MAX_Z_M)
    } else {
        pos[2].max(0.0)
    };
    [pos[0], pos[1], z]
}

/// Whether the controller flies `medium` with the water configuration (underwater side).
pub fn water_side(medium: MediumMode) -> bool {
    matches!(
        medium,
        MediumMode::Water | MediumMode::EntryFlip | MediumMode::EntryDive | MediumMode::ExitFlip
    )
}

fn hdist(a: [f32; 3], b: [f32; 3]) -> f32 {
    sqrtf((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]))
}

impl Navigator {
    /// Idle.
    pub const fn new() -> Self {
        Self {
            task: Task::Idle,
            sp_m: None,
            settled_since_us: None,
            last_us: None,
            last: None,
            reported: false,
        }
    }

    /// Current task.
    pub fn task(&self) -> Task {
        self.task
    }

    /// Start a new task (the moving target restarts from the vehicle).
    pub fn set_task(&mut self, task: Task) {
        if task != self.task {
            self.task = task;
            self.sp_m = None;
            self.settled_since_us = None;
            self.reported = false;
        }
    }

    /// Change the goal of a Goto or Velocity task without restarting its moving target
    /// (offboard streams, mission legs that stay in place).
    pub fn update_task(&mut self, task: Task) {
        let same_kind = matches!(
            (self.task, task),
            (Task::Goto { .. }, Task::Goto { .. }) | (Task::Velocity { .. }, Task::Velocity { .. })
        );
        if same_kind {
            self.task = task;
        } else {
            self.set_task(task);
        }
    }

    /// The last setpoint handed out.
    pub fn last_setpoint(&self) -> Option<Setpoint> {
        self.last
    }

    /// One step at `now_us` with feedback `fb` and the controller's current `medium`.
    pub fn update(
        &mut self,
        now_us: u64,
        fb: &Feedback,
        medium: MediumMode,
        cfg: &NavConfig,
        crossing: &Crossing,
        home_enu_m: [f32; 3],
    ) -> NavOutput {
        let dt_s = match self.last_us {
            Some(t) if now_us > t => ((now_us - t) as f32 * 1e-6).min(0.5),
            _ => 0.0,
        };
        self.last_us = Some(now_us);
        let pos = fb.position_enu_m;
        let h = pos[2];
        let yaw_now = fb.euler_rad[2];
        let mut event = None;

        let (goal, yaw, speed, activity) = match self.task {
            Task::Idle => {
                self.sp_m = None;
                let sp = Setpoint {
                    position_enu_m: [pos[0], pos[1], 0.0],
                    velocity_enu_m_s: [0.0; 3],
                    yaw_rad: yaw_now,
                };
                self.last = Some(sp);
                return NavOutput {
                    setpoint: sp,
                    motors: false,
                    activity: Activity::OnSurface,
                    event: None,
                };
            }
            Task::Velocity {
                velocity_enu_m_s,
                yaw_rad,
            } => {
                let v = clamp_velocity(velocity_enu_m_s);
                let mut sp = self.sp_m.unwrap_or(pos);
                for (s, vi) in sp.iter_mut().zip(v.iter()) {
                    *s += vi * dt_s;
                }
                self.sp_m = Some(sp);
                let out = Setpoint {
                    position_enu_m: sp,
                    velocity_enu_m_s: v,
                    yaw_rad,
                };
                self.last = Some(out);
                return NavOutput {
                    setpoint: out,
                    motors: true,
                    activity: Activity::Moving,
                    event: None,
                };
            }
            Task::Goto {
                target_enu_m,
                yaw_rad,
                speed_m_s,
            } => (target_enu_m, yaw_rad, speed_m_s, Activity::Moving),
            Task::Takeoff {
                xy,
                altitude_m,
                yaw_rad,
            } => {
                if fabsf(h - altitude_m) <= cfg.acceptance_radius_m.max(0.1) {
                    event = Some(NavEvent::TakeoffDone);
                }
                (
                    [xy[0], xy[1], altitude_m],
                    yaw_rad,
                    None,
                    Activity::TakingOff,
                )
            }
            Task::Land { xy, yaw_rad } => {
                let above = [xy[0], xy[1], 0.0];
                let on_own_side = clamp_to_side([xy[0], xy[1], h], water_side(medium));
                let far = hdist(pos, above) > cfg.acceptance_radius_m.max(0.2);
                if far && self.settled_since_us.is_none() {
                    (on_own_side, yaw_rad, None, Activity::Moving)
                } else {
                    (above, yaw_rad, None, Activity::Landing)
                }
            }
            Task::Rtl {
                phase,
                yaw_rad,
                goal_enu_m,
            } => {
                let end = goal_enu_m.unwrap_or([home_enu_m[0], home_enu_m[1], 0.0]);
                let next = |phase| Task::Rtl {
                    phase,
                    yaw_rad,
                    goal_enu_m,
                };
                match phase {
                    RtlPhase::Climb { xy, alt_m } => {
                        if h >= alt_m - cfg.acceptance_radius_m.max(0.1) && !water_side(medium) {
                            self.task = next(RtlPhase::Return { alt_m });
                            self.sp_m = None;
                        }
                        ([xy[0], xy[1], alt_m], yaw_rad, None, Activity::Moving)
                    }
                    RtlPhase::Return { alt_m } => {
                        let goal = [end[0], end[1], alt_m];
                        if hdist(pos, goal) <= cfg.acceptance_radius_m.max(0.2) {
                            self.task = next(RtlPhase::Descend);
                            self.sp_m = None;
                        }
                        (goal, yaw_rad, None, Activity::Moving)
                    }
                    // A rally point off the surface: go there and hold.
                    RtlPhase::Descend if end[2] != 0.0 => (end, yaw_rad, None, Activity::Moving),
                    RtlPhase::Descend => ([end[0], end[1], 0.0], yaw_rad, None, Activity::Landing),
                }
            }
        };

        let landing = activity == Activity::Landing;
        let (setpoint, arrived) =
            self.fly_to(goal, yaw, speed, landing, fb, medium, cfg, crossing, dt_s);

        if landing {
            let still = fabsf(h) <= SURFACE_ALT_M
                && fabsf(fb.velocity_enu_m_s[2]) <= SURFACE_VZ_M_S
                && !medium.is_critical()
                && arrived;
            self.settled_since_us = if still {
                Some(self.settled_since_us.unwrap_or(now_us))
            } else {
                None
            };
            if let Some(t) = self.settled_since_us {
                if now_us.saturating_sub(t) as f32 * 1e-6 >= cfg.land_disarm_time_s {
                    event = Some(NavEvent::AtSurface);
                }
            }
        }
        self.last = Some(setpoint);
        if event.is_some() {
            if self.reported {
                event = None;
            }
            self.reported = true;
        }
        NavOutput {
            setpoint,
            motors: true,
            activity,
            event,
        }
    }

    /// Setpoint toward `goal`, and whether the moving target has arrived there.
    #[allow(clippy::too_many_arguments)]
    fn fly_to(
        &mut self,
        goal: [f32; 3],
        yaw_rad: f32,
        speed_m_s: Option<f32>,
        landing: bool,
        fb: &Feedback,
        medium: MediumMode,
        cfg: &NavConfig,
        crossing: &Crossing,
        dt_s: f32,
    ) -> (Setpoint, bool) {
        let pos = fb.position_enu_m;
        let h = pos[2];
        let goal_water = goal[2] < 0.0;
        let direct = |goal: [f32; 3]| Setpoint {
            position_enu_m: goal,
            velocity_enu_m_s: [0.0; 3],
            yaw_rad,
        };
        // Mid-crossing or in the fallback: the controller owns the motion.
        if medium.is_critical() || medium == MediumMode::Surface {
            self.sp_m = None;
            return (direct(goal), true);
        }
        let veh_water = water_side(medium);
        let mut target = goal;
        if veh_water != goal_water {
            if crossing.hands_over(h, hdist(pos, goal)) {
                // In the layer, or above/below the goal: the controller crosses from here.
                self.sp_m = None;
                return (direct(goal), true);
            }
            // Travel on the vehicle's side, outside the layer, to above (below) the goal first.
            let z = self.sp_m.map(|s| s[2]).unwrap_or(h);
            target = [goal[0], goal[1], crossing.keep_outside(z, veh_water)];
        }
        let side_water = target[2] < 0.0;
        let mut sp = clamp_to_side(self.sp_m.unwrap_or(pos), side_water);
        let vh = speed_m_s
            .filter(|s| s.is_finite() && *s > 0.0)
            .unwrap_or(if side_water {
                cfg.cruise_speed_water_m_s
            } else {
                cfg.cruise_speed_air_m_s
            });
        let vz = if landing && fabsf(sp[2]) <= LAND_SLOW_ALT_M {
            cfg.land_speed_m_s
        } else {
            cfg.climb_speed_m_s
        };
        let d = [target[0] - sp[0], target[1] - sp[1], target[2] - sp[2]];
        let dxy = sqrtf(d[0] * d[0] + d[1] * d[1]);
        let dist_m = sqrtf(dxy * dxy + d[2] * d[2]);
        // Time to the target at the full speeds (the slower axis sets it), then the speed along
        // the line capped so the target can still stop at the end with NAV_DECEL_M_S2 (the
        // feed-forward is this same velocity).
        let t_s = (dxy / vh.max(1e-3)).max(fabsf(d[2]) / vz.max(1e-3));
        let speed_m_s = if t_s > 1e-6 {
            let decel_m_s2 = NAV_DECEL_M_S2[usize::from(side_water)];
            (dist_m / t_s).min(sqrtf(2.0 * decel_m_s2 * dist_m))
        } else {
            0.0
        };
        let (vel, arrived) = if dist_m <= (speed_m_s * dt_s).max(ARRIVE_SNAP_M) {
            sp = target;
            ([0.0; 3], true)
        } else {
            let k = speed_m_s / dist_m;
            let v = [d[0] * k, d[1] * k, d[2] * k];
            for i in 0..3 {
                sp[i] += v[i] * dt_s;
            }
            (v, false)
        };
        self.sp_m = Some(sp);
        (
            Setpoint {
                position_enu_m: sp,
                velocity_enu_m_s: vel,
                yaw_rad,
            },
            arrived && target == goal,
        )
    }
}

fn clamp_velocity(v: [f32; 3]) -> [f32; 3] {
    let v = [
        if v[0].is_finite() { v[0] } else { 0.0 },
        if v[1].is_finite() { v[1] } else { 0.0 },
        if v[2].is_finite() { v[2] } else { 0.0 },
    ];
    // hypot: 1e38 m/s must clamp to the limit, not overflow to a speed of 0.
    let vxy = libm::hypotf(v[0], v[1]);
    let k = if vxy > MAX_OFFBOARD_V_M_S[0] {
        MAX_OFFBOARD_V_M_S[0] / vxy
    } else {
        1.0
    };
    [
        v[0] * k,
        v[1] * k,
        v[2].clamp(-MAX_OFFBOARD_V_M_S[1], MAX_OFFBOARD_V_M_S[1]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT_US: u64 = 10_000;

    /// How the controller of the default parameter table crosses.
    fn table_crossing() -> Crossing {
        Crossing::from_params(&crate::params::ParamStore::new())
    }

    fn fb_at(p: [f32; 3]) -> Feedback {
        Feedback {
            position_enu_m: p,
            ..Feedback::at_rest()
        }
    }

    /// Run the navigator with the vehicle following the setpoint perfectly.
    fn fly(
        nav: &mut Navigator,
        start: [f32; 3],
        medium: MediumMode,
        seconds: f32,
    ) -> (Feedback, Vec<NavEvent>) {
        let cfg = NavConfig::default();
        let mut fb = fb_at(start);
        let mut events = Vec::new();
        let steps = (seconds * 1e6 / DT_US as f32) as u64;
        let cr = table_crossing();
        for k in 0..steps {
            let out = nav.update(k * DT_US, &fb, medium, &cfg, &cr, [0.0; 3]);
            fb.velocity_enu_m_s = out.setpoint.velocity_enu_m_s;
            fb.position_enu_m = out.setpoint.position_enu_m;
            if let Some(e) = out.event {
                events.push(e);
            }
        }
        (fb, events)
    }
    use std::vec::Vec;

    #[test]
    fn test_idle_on_surface_motors_off_target_at_surface() {
        let mut nav = Navigator::new();
        let out = nav.update(
            0,
            &fb_at([1.0, 2.0, -0.05]),
            MediumMode::Air,
            &NavConfig::default(),
            &table_crossing(),
            [0.0; 3],
        );
        assert!(!out.motors);
        assert_eq!(out.setpoint.position_enu_m, [1.0, 2.0, 0.0]);
        assert_eq!(out.activity, Activity::OnSurface);
    }

    #[test]
    fn test_surface_takeoff_never_targets_water_and_finishes() {
        let mut nav = Navigator::new();
        nav.set_task(Task::Takeoff {
            xy: [0.0, 0.0],
            altitude_m: 2.5,
            yaw_rad: 0.0,
        });
        let cfg = NavConfig::default();
        let fb = fb_at([0.0, 0.0, -0.05]);
        let out = nav.update(0, &fb, MediumMode::Air, &cfg, &table_crossing(), [0.0; 3]);
        assert!(out.setpoint.position_enu_m[2] >= 0.0, "{out:?}");
        let out = nav.update(
            100_000,
            &fb,
            MediumMode::Air,
            &cfg,
            &table_crossing(),
            [0.0; 3],
        );
        // Climbs at NAV_CLIMB_SPD: 0.1 m after 0.1 s.
        assert!(
            (out.setpoint.position_enu_m[2] - 0.1).abs() < 1e-4,
            "{out:?}"
        );
        assert!((out.setpoint.velocity_enu_m_s[2] - 1.0).abs() < 1e-4);
        let (fb, events) = fly(&mut nav, [0.0, 0.0, 0.0], MediumMode::Air, 4.0);
        assert!(events.contains(&NavEvent::TakeoffDone));
        assert!((fb.position_enu_m[2] - 2.5).abs() < 1e-3);
    }

    #[test]
    fn test_air_goto_moves_at_cruise_speed_on_a_straight_line() {
        let mut nav = Navigator::new();
        nav.set_task(Task::Goto {
            target_enu_m: [10.0, 0.0, 3.0],
            yaw_rad: 0.0,
            speed_m_s: Some(2.0),
        });
        let (fb, _) = fly(&mut nav, [0.0, 0.0, 3.0], MediumMode::Air, 2.0);
        assert!(
            (fb.position_enu_m[0] - 4.0).abs() < 0.05,
            "{:?}",
            fb.position_enu_m
        );
        assert!((fb.velocity_enu_m_s[0] - 2.0).abs() < 1e-3);
    }

    /// Fly a Goto from `start` to `goal` in `medium` with a perfect follower; per step the
    /// distance left to the goal, the feed-forward speed and the target's actual speed.
    fn goto_profile(
        start: [f32; 3],
        goal: [f32; 3],
        medium: MediumMode,
        seconds: f32,
    ) -> Vec<(f32, f32, f32)> {
        let mut nav = Navigator::new();
        nav.set_task(Task::Goto {
            target_enu_m: goal,
            yaw_rad: 0.0,
            speed_m_s: None,
        });
        let cfg = NavConfig::default();
        let mut fb = fb_at(start);
        let mut rows = Vec::new();
        let steps = (seconds * 1e6 / DT_US as f32) as u64;
        let norm = |v: [f32; 3]| sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        let cr = table_crossing();
        for k in 0..steps {
            let out = nav.update(k * DT_US, &fb, medium, &cfg, &cr, [0.0; 3]);
            let p = out.setpoint.position_enu_m;
            let moved = [
                p[0] - fb.position_enu_m[0],
                p[1] - fb.position_enu_m[1],
                p[2] - fb.position_enu_m[2],
            ];
            let left = [goal[0] - p[0], goal[1] - p[1], goal[2] - p[2]];
            let actual = if k == 0 {
                0.0
            } else {
                norm(moved) / (DT_US as f32 * 1e-6)
            };
            rows.push((norm(left), norm(out.setpoint.velocity_enu_m_s), actual));
            fb.velocity_enu_m_s = out.setpoint.velocity_enu_m_s;
            fb.position_enu_m = p;
        }
        rows
    }

    /// The target's speed never exceeds the cruise speed, follows sqrt(2 a d) down over the end
    /// of the leg, arrives at zero speed (no dead stop from cruise) and matches the feed-forward.
    fn check_ramp(rows: &[(f32, f32, f32)], cruise_m_s: f32, decel_m_s2: f32) {
        let dt_s = DT_US as f32 * 1e-6;
        let ramp_m = cruise_m_s * cruise_m_s / (2.0 * decel_m_s2);
        assert!(
            rows.iter().any(|r| r.1 > 0.999 * cruise_m_s),
            "reaches cruise"
        );
        let arrived = rows.iter().position(|r| r.0 == 0.0).expect("arrives");
        for (k, &(left_m, ff_m_s, actual_m_s)) in rows.iter().enumerate() {
            assert!(ff_m_s <= cruise_m_s * (1.0 + 1e-4), "step {k}: {ff_m_s}");
            assert!(
                actual_m_s <= cruise_m_s * (1.0 + 1e-3),
                "step {k}: {actual_m_s}"
            );
            // never faster than a target that can still stop at the waypoint (from where it
            // was at the start of the step)
            let before_m = left_m + ff_m_s * dt_s;
            assert!(
                ff_m_s <= sqrtf(2.0 * decel_m_s2 * before_m) + 1e-4,
                "step {k}: {ff_m_s} m/s with {before_m} m left"
            );
            if k > 0 && k < arrived {
                // the feed-forward is the target's own motion this step
                assert!((actual_m_s - ff_m_s).abs() <= 2e-3, "step {k}");
                // and it slows no harder than the deceleration (no stop dead)
                let dv = rows[k - 1].1 - ff_m_s;
                assert!(dv <= decel_m_s2 * dt_s * 1.05 + 1e-4, "step {k}: dv {dv}");
            }
            if k >= arrived {
                assert_eq!((left_m, ff_m_s), (0.0, 0.0), "step {k}: stays");
            }
        }
        // at cruise speed until the ramp, then slower
        let slowing = rows.iter().position(|r| r.0 < ramp_m).unwrap();
        assert!(rows[slowing - 1].1 > 0.99 * cruise_m_s);
        assert!(
            rows[arrived - 1].1 < 0.05 * cruise_m_s,
            "{:?}",
            rows[arrived - 1]
        );
    }

    #[test]
    fn test_air_goto_target_ramps_down_to_zero_speed_at_the_waypoint() {
        let cfg = NavConfig::default();
        let rows = goto_profile([0.0, 0.0, 3.0], [10.0, 0.0, 3.0], MediumMode::Air, 15.0);
        check_ramp(&rows, cfg.cruise_speed_air_m_s, NAV_DECEL_M_S2[0]);
        // the ramp costs v / (2 a) = 1 s over 10 m at 1 m/s (less the last millimetre's
        // 0.06 s, which is snapped)
        let arrived = rows.iter().position(|r| r.0 == 0.0).unwrap() as f32 * 0.01;
        assert!((arrived - 11.0).abs() < 0.1, "{arrived}");
    }

    #[test]
    fn test_water_goto_target_ramps_down_to_zero_speed_at_the_waypoint() {
        let cfg = NavConfig::default();
        let rows = goto_profile([0.0, 0.0, -3.0], [3.0, 4.0, -3.0], MediumMode::Water, 15.0);
        check_ramp(&rows, cfg.cruise_speed_water_m_s, NAV_DECEL_M_S2[1]);
        // diagonal with a dive: the 3D speed ramps too, and still never exceeds the cruise speed
        let rows = goto_profile([0.0, 0.0, -3.0], [3.0, 4.0, -4.0], MediumMode::Water, 15.0);
        check_ramp(&rows, 0.5 * sqrtf(1.0 + 1.0 / 25.0), NAV_DECEL_M_S2[1]);
    }

    #[test]
    fn test_air_goto_below_surface_approaches_then_hands_goal_over() {
        let mut nav = Navigator::new();
        let goal = [10.0, 0.0, -3.0];
        nav.set_task(Task::Goto {
            target_enu_m: goal,
            yaw_rad: 0.0,
            speed_m_s: None,
        });
        let cfg = NavConfig::default();
        let cr = table_crossing();
        // Far from the goal in air: the target stays on the air side, heading for the goal.
        let out = nav.update(
            0,
            &fb_at([0.0, 0.0, 3.0]),
            MediumMode::Air,
            &cfg,
            &cr,
            [0.0; 3],
        );
        assert!(out.setpoint.position_enu_m[2] > 0.0);
        let (fb, _) = fly(&mut nav, [0.0, 0.0, 3.0], MediumMode::Air, 8.0);
        assert!(
            (fb.position_enu_m[0] - 8.0).abs() < 0.1,
            "{:?}",
            fb.position_enu_m
        );
        assert!(
            (fb.position_enu_m[2] - 3.0).abs() < 1e-3,
            "{:?}",
            fb.position_enu_m
        );
        // Above the goal: the controller gets the goal itself.
        let out = nav.update(
            20_000_000,
            &fb_at([10.0, 0.0, 3.0]),
            MediumMode::Air,
            &cfg,
            &cr,
            [0.0; 3],
        );
        assert_eq!(out.setpoint.position_enu_m, goal);
        // Mid-crossing: still the goal.
        let out = nav.update(
            20_010_000,
            &fb_at([10.0, 0.0, 0.0]),
            MediumMode::EntryFlip,
            &cfg,
            &cr,
            [0.0; 3],
        );
        assert_eq!(out.setpoint.position_enu_m, goal);
        // Underwater: moving target again, starting where the vehicle is.
        let out = nav.update(
            20_020_000,
            &fb_at([10.0, 0.0, -0.5]),
            MediumMode::Water,
            &cfg,
            &cr,
            [0.0; 3],
        );
        assert!(
            (out.setpoint.position_enu_m[2] - -0.51).abs() < 0.01,
            "{out:?}"
        );
    }

    #[test]
    fn test_goto_across_the_surface_hands_over_within_half_the_crossing_radius() {
        let cr = table_crossing();
        let cfg = NavConfig::default();
        let mut nav = Navigator::new();
        let mut now_us = 0;
        let mut step = |nav: &mut Navigator, goal: [f32; 3], pos: [f32; 3], medium| {
            nav.set_task(Task::Goto {
                target_enu_m: goal,
                yaw_rad: 0.0,
                speed_m_s: None,
            });
            now_us += DT_US;
            nav.update(now_us, &fb_at(pos), medium, &cfg, &cr, [0.0; 3])
                .setpoint
                .position_enu_m
        };
        // GIVEN a goal under water, the vehicle 1 m up in air
        let goal = [10.0, 0.0, -3.0];
        let at = |d: f32, h: f32| [goal[0] - d * cr.cross_radius_m, 0.0, h];
        // WHEN 0.6 MOD_XY_RAD away THEN the moving target stays outside the layer on the air
        // side, where the controller does not take it for an approach
        let sp = step(&mut nav, goal, at(0.6, 1.0), MediumMode::Air);
        assert!(sp[2] >= cr.edge_m() && !cr.leads_into_layer(1.0, sp[2], false));
        // WHEN within half the radius THEN the controller gets the goal itself
        assert_eq!(step(&mut nav, goal, at(0.5, 1.0), MediumMode::Air), goal);
        // WHEN in the layer, however far THEN the goal too (the controller's layer hold)
        assert_eq!(step(&mut nav, goal, at(5.0, 0.1), MediumMode::Air), goal);
        // and under water toward a goal above, mirrored
        let goal = [0.0, 10.0, 2.0];
        let at = |d: f32| [0.0, goal[1] - d * cr.cross_radius_m, -1.0];
        let sp = step(&mut nav, goal, at(0.6), MediumMode::Water);
        assert!(sp[2] <= -cr.edge_m() && !cr.leads_into_layer(-1.0, sp[2], true));
        assert_eq!(step(&mut nav, goal, at(0.5), MediumMode::Water), goal);
    }

    #[test]
    fn test_surface_dive_crosses_in_place() {
        let mut nav = Navigator::new();
        let goal = [5.0, 0.0, -2.0];
        nav.set_task(Task::Goto {
            target_enu_m: goal,
            yaw_rad: 0.0,
            speed_m_s: None,
        });
        let out = nav.update(
            0,
            &fb_at([0.0, 0.0, -0.05]),
            MediumMode::Air,
            &NavConfig::default(),
            &table_crossing(),
            [0.0; 3],
        );
        assert_eq!(out.setpoint.position_enu_m, goal);
    }

    #[test]
    fn test_land_descends_then_reports_at_surface() {
        let mut nav = Navigator::new();
        nav.set_task(Task::Land {
            xy: [0.0, 0.0],
            yaw_rad: 0.0,
        });
        let (fb, events) = fly(&mut nav, [0.0, 0.0, 3.0], MediumMode::Air, 12.0);
        assert!(fb.position_enu_m[2].abs() < 1e-3);
        assert_eq!(events, [NavEvent::AtSurface]);
    }

    #[test]
    fn test_rtl_from_air_climbs_returns_descends() {
        let mut nav = Navigator::new();
        nav.set_task(Task::Rtl {
            phase: RtlPhase::Climb {
                xy: [6.0, 8.0],
                alt_m: 5.0,
            },
            yaw_rad: 0.0,
            goal_enu_m: None,
        });
        let (fb, events) = fly(&mut nav, [6.0, 8.0, 2.0], MediumMode::Air, 40.0);
        assert!(
            fb.position_enu_m.iter().all(|v| v.abs() < 1e-2),
            "{:?}",
            fb.position_enu_m
        );
        assert_eq!(events, [NavEvent::AtSurface]);
    }

    #[test]
    fn test_rtl_to_rally_point_in_air_holds_there_without_landing() {
        // GIVEN an RTL to a rally point 3 m up, 6 m east
        let mut nav = Navigator::new();
        nav.set_task(Task::Rtl {
            phase: RtlPhase::Climb {
                xy: [0.0, 0.0],
                alt_m: 5.0,
            },
            yaw_rad: 0.0,
            goal_enu_m: Some([6.0, 0.0, 3.0]),
        });
        // WHEN flown long enough
        let (fb, events) = fly(&mut nav, [0.0, 0.0, 2.0], MediumMode::Air, 40.0);
        // THEN the vehicle is at the rally point, holding (no landing event)
        let p = fb.position_enu_m;
        assert!(
            (p[0] - 6.0).abs() < 1e-2 && (p[2] - 3.0).abs() < 1e-2,
            "{p:?}"
        );
        assert!(events.is_empty(), "{events:?}");
        // AND a rally point on the surface is landed on
        let mut nav = Navigator::new();
        nav.set_task(Task::Rtl {
            phase: RtlPhase::Descend,
            yaw_rad: 0.0,
            goal_enu_m: Some([1.0, 1.0, 0.0]),
        });
        let (fb, events) = fly(&mut nav, [1.0, 1.0, 2.0], MediumMode::Air, 15.0);
        assert!(fb.position_enu_m[2].abs() < 1e-2);
        assert_eq!(events, [NavEvent::AtSurface]);
    }

    #[test]
    fn test_velocity_task_integrates_and_clamps() {
        let mut nav = Navigator::new();
        nav.set_task(Task::Velocity {
            velocity_enu_m_s: [100.0, 0.0, f32::NAN],
            yaw_rad: 0.0,
        });
        let (fb, _) = fly(&mut nav, [0.0; 3], MediumMode::Air, 1.0);
        assert!(
            (fb.position_enu_m[0] - 5.0).abs() < 0.1,
            "{:?}",
            fb.position_enu_m
        );
        assert_eq!(fb.position_enu_m[2], 0.0);
    }
}
