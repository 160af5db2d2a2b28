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
use crate::frames::wrap_pi;
use crate::params::nav::{NavConfig, VelocityLimits};
use libm::{fabsf, sqrtf};

/// Vertical distance to the surface below which landings use the landing speed [m].
const LAND_SLOW_ALT_M: f32 = 1.5;
/// A vehicle this close to the surface [m] ...
const SURFACE_ALT_M: f32 = 0.3;
/// ... and this slow vertically [m/s] is at the surface.
const SURFACE_VZ_M_S: f32 = 0.25;
/// Highest z of a target that must stay underwater [m] (the controller reads z < 0 as water).
const WATER_SIDE_MAX_Z_M: f32 = -0.01;
/// How far the reference of a velocity (or position + velocity) stream may be from the vehicle,
/// in air and under water, horizontally and vertically [m]: the reference never runs ahead of a
/// vehicle that cannot follow, so a stop (zero velocity) is a stop within the braking distance
/// v^2 / (2 a) plus this, never a target left far ahead.
pub const VELOCITY_LEASH_M: [f32; 2] = [0.5, 0.25];
/// A moving target's reference closes the last of its gap at gap / this [m/s per m, s].
const TRACK_CLOSE_S: f32 = 1.0;
/// The heading reference of a velocity stream gets to NAV_YAWR_MAX in this time [s].
const YAW_RAMP_S: f32 = 1.0;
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
    /// Move at a velocity (offboard velocity setpoints): the reference velocity changes at
    /// most at the acceleration limit and the reference stays on a leash near the vehicle
    /// ([`VELOCITY_LEASH_M`]) and on its side of the surface (a velocity never crosses it).
    Velocity {
        /// Velocity, ENU [m/s].
        velocity_enu_m_s: [f32; 3],
        /// Yaw, paper convention [rad] (turned to at NAV_YAWR_MAX, the short way).
        yaw_rad: f32,
        /// Yaw rate, ENU [rad/s]; Some: turn at it (`yaw_rad` unused).
        yaw_rate_rad_s: Option<f32>,
    },
    /// Follow a moving target (offboard position + velocity setpoints): the reference moves
    /// with the target's velocity (feed-forward, within the speed limits) and closes the gap to
    /// it at the cruise speed; a target across the surface is flown to as a [`Task::Goto`].
    Track {
        /// The target when it was given, ENU [m] (it moves on at `velocity_enu_m_s`).
        target_enu_m: [f32; 3],
        /// The target's velocity, ENU [m/s].
        velocity_enu_m_s: [f32; 3],
        /// Yaw [rad] (as for `Velocity`).
        yaw_rad: f32,
        /// Yaw rate [rad/s] (as for `Velocity`).
        yaw_rate_rad_s: Option<f32>,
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
    /// The reference velocity of a Velocity or Track task (None: start from the vehicle's).
    v_ref_m_s: Option<[f32; 3]>,
    /// The rate-limited heading of a Velocity or Track task [rad] and its rate [rad/s].
    yaw_ref_rad: Option<f32>,
    yaw_rate_ref_rad_s: f32,
    /// When the Track task's target was given [us] (set at the first step after it).
    track_since_us: Option<u64>,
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
            v_ref_m_s: None,
            yaw_ref_rad: None,
            yaw_rate_ref_rad_s: 0.0,
            track_since_us: None,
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
            self.v_ref_m_s = None;
            self.yaw_ref_rad = None;
            self.yaw_rate_ref_rad_s = 0.0;
            self.track_since_us = None;
        }
    }

    /// Change the goal of a Goto or Velocity task without restarting its moving target
    /// (offboard streams, mission legs that stay in place).
    pub fn update_task(&mut self, task: Task) {
        let same_kind = matches!(
            (self.task, task),
            (Task::Goto { .. }, Task::Goto { .. })
                | (Task::Velocity { .. }, Task::Velocity { .. })
                | (Task::Track { .. }, Task::Track { .. })
        );
        if same_kind {
            if task != self.task {
                self.track_since_us = None;
            }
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
                yaw_rate_rad_s,
            } => {
                let (p, v) = self.follow(velocity_enu_m_s, None, fb, medium, cfg, dt_s);
                let yaw = self.heading(yaw_rad, yaw_rate_rad_s, yaw_now, cfg, dt_s);
                return self.moving(p, v, yaw);
            }
            Task::Track {
                target_enu_m,
                velocity_enu_m_s,
                yaw_rad,
                yaw_rate_rad_s,
            } => {
                let yaw = self.heading(yaw_rad, yaw_rate_rad_s, yaw_now, cfg, dt_s);
                let since = *self.track_since_us.get_or_insert(now_us);
                let age_s = now_us.saturating_sub(since) as f32 * 1e-6;
                if (target_enu_m[2] < 0.0) != heading_for_water(medium, fb) {
                    // Placed across the surface: crossed to as a go-to is.
                    self.v_ref_m_s = None;
                    let (sp, _) = self.fly_to(
                        target_enu_m,
                        yaw,
                        None,
                        false,
                        fb,
                        medium,
                        cfg,
                        crossing,
                        dt_s,
                    );
                    return self.moving(sp.position_enu_m, sp.velocity_enu_m_s, yaw);
                }
                let v = velocity_enu_m_s;
                let moved = [
                    target_enu_m[0] + v[0] * age_s,
                    target_enu_m[1] + v[1] * age_s,
                    target_enu_m[2] + v[2] * age_s,
                ];
                let (p, v) = self.follow(v, Some(moved), fb, medium, cfg, dt_s);
                return self.moving(p, v, yaw);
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

    /// A Velocity or Track step's output: moving, motors on.
    fn moving(&mut self, p: [f32; 3], v: [f32; 3], yaw_rad: f32) -> NavOutput {
        let out = Setpoint {
            position_enu_m: p,
            velocity_enu_m_s: v,
            yaw_rad,
        };
        self.last = Some(out);
        NavOutput {
            setpoint: out,
            motors: true,
            activity: Activity::Moving,
            event: None,
        }
    }

    /// The reference of a velocity stream (`target` None) or of a moving target (`target`, now
    /// where it has moved to): its velocity, `v_cmd` clamped to the speed limits of the side the
    /// vehicle is on (plus, toward a target, the closing speed), changes at most at the
    /// acceleration limit, so zero means braking at once; its position moves at that velocity,
    /// stays within [`VELOCITY_LEASH_M`] of the vehicle and on its side of the surface.
    /// Position and feed-forward, ENU.
    fn follow(
        &mut self,
        v_cmd: [f32; 3],
        target: Option<[f32; 3]>,
        fb: &Feedback,
        medium: MediumMode,
        cfg: &NavConfig,
        dt_s: f32,
    ) -> ([f32; 3], [f32; 3]) {
        let water = heading_for_water(medium, fb);
        let side = usize::from(water);
        let lim = &cfg.velocity_limits;
        let pos = fb.position_enu_m;
        let mut sp = clamp_to_side(self.sp_m.unwrap_or(pos), water);
        if medium.is_critical() || medium == MediumMode::Surface {
            // Mid-crossing (begun before the stream) or in the fallback: hold on the side the
            // vehicle is bound for; the controller owns the motion.
            self.sp_m = Some(sp);
            self.v_ref_m_s = Some([0.0; 3]);
            return (sp, [0.0; 3]);
        }
        let mut goal_v = v_cmd;
        if let Some(t) = target {
            // Close the gap at the cruise speed, slowing over its end as a go-to does, and
            // in proportion over the last [`TRACK_CLOSE_S`] (a stream's jitter is not chased).
            let d = [t[0] - sp[0], t[1] - sp[1], t[2] - sp[2]];
            let dist_m = sqrtf(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            let cruise = if water {
                cfg.cruise_speed_water_m_s
            } else {
                cfg.cruise_speed_air_m_s
            };
            let u = cruise
                .min(sqrtf(2.0 * NAV_DECEL_M_S2[side] * dist_m))
                .min(dist_m / TRACK_CLOSE_S);
            if dist_m > ARRIVE_SNAP_M {
                for i in 0..3 {
                    goal_v[i] += d[i] * u / dist_m;
                }
            }
        }
        let goal_v = clamp_velocity(goal_v, lim, side);
        let mut v = self
            .v_ref_m_s
            .unwrap_or_else(|| clamp_velocity(fb.velocity_enu_m_s, lim, side));
        let a = lim.accel_m_s2[side] * dt_s;
        let (dx, dy) = (goal_v[0] - v[0], goal_v[1] - v[1]);
        let n = libm::hypotf(dx, dy);
        let k = if n > a { a / n } else { 1.0 };
        v[0] += dx * k;
        v[1] += dy * k;
        v[2] += (goal_v[2] - v[2]).clamp(-a, a);
        for i in 0..3 {
            sp[i] += v[i] * dt_s;
        }
        // On the leash: never further from the vehicle than it can be stopped from.
        let leash = VELOCITY_LEASH_M[side];
        let (ex, ey) = (sp[0] - pos[0], sp[1] - pos[1]);
        let n = libm::hypotf(ex, ey);
        if n > leash {
            sp[0] = pos[0] + ex * leash / n;
            sp[1] = pos[1] + ey * leash / n;
        }
        sp[2] = sp[2].clamp(pos[2] - leash, pos[2] + leash);
        // Never across the surface: a velocity toward it stops at it.
        let sided = clamp_to_side(sp, water);
        if sided[2] != sp[2] {
            v[2] = 0.0;
        }
        self.sp_m = Some(sided);
        self.v_ref_m_s = Some(v);
        (sided, v)
    }

    /// The heading reference of a Velocity or Track task: turning at `yaw_rate_rad_s` if given,
    /// else toward `yaw_rad` the short way round, at most at NAV_YAWR_MAX, its rate changing by
    /// at most NAV_YAWR_MAX per [`YAW_RAMP_S`] and slowing over the end so it arrives at rest
    /// (the attitude law tracks the heading with a lag of rate k2/k1 and little torque to spare:
    /// a reference that stops dead is overshot); it starts from the last setpoint's heading (the
    /// vehicle's, `yaw_now`, at first) [rad].
    fn heading(
        &mut self,
        yaw_rad: f32,
        yaw_rate_rad_s: Option<f32>,
        yaw_now: f32,
        cfg: &NavConfig,
        dt_s: f32,
    ) -> f32 {
        let max = cfg.velocity_limits.yaw_rate_rad_s;
        let accel = max / YAW_RAMP_S;
        let from = self
            .yaw_ref_rad
            .or(self.last.map(|s| s.yaw_rad))
            .unwrap_or(yaw_now);
        let w0 = self.yaw_rate_ref_rad_s;
        let (w, y) = match yaw_rate_rad_s {
            Some(w) => {
                let w = w0 + (w.clamp(-max, max) - w0).clamp(-accel * dt_s, accel * dt_s);
                (w, from + w * dt_s)
            }
            None => {
                let e = wrap_pi(yaw_rad - from);
                let goal = sqrtf(2.0 * accel * fabsf(e)).min(max).copysign(e);
                let w = w0 + (goal - w0).clamp(-accel * dt_s, accel * dt_s);
                if fabsf(e) <= fabsf(w * dt_s).max(1e-4) {
                    (0.0, yaw_rad)
                } else {
                    (w, from + w * dt_s)
                }
            }
        };
        let y = wrap_pi(y);
        self.yaw_ref_rad = Some(y);
        self.yaw_rate_ref_rad_s = w;
        y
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

/// `v` within the speed limits of `side` (0 air, 1 water): horizontal as a vector, up and down;
/// a component that is no number counts as 0 (the decoder has refused those already).
fn clamp_velocity(v: [f32; 3], lim: &VelocityLimits, side: usize) -> [f32; 3] {
    let v = [
        if v[0].is_finite() { v[0] } else { 0.0 },
        if v[1].is_finite() { v[1] } else { 0.0 },
        if v[2].is_finite() { v[2] } else { 0.0 },
    ];
    // hypot: 1e38 m/s must clamp to the limit, not overflow to a speed of 0.
    let vxy = libm::hypotf(v[0], v[1]);
    let max_xy = lim.speed_xy_m_s[side];
    let k = if vxy > max_xy { max_xy / vxy } else { 1.0 };
    [
        v[0] * k,
        v[1] * k,
        v[2].clamp(-lim.speed_down_m_s[side], lim.speed_up_m_s[side]),
    ]
}

/// The side of the surface the vehicle is on, or, mid-crossing, the side the crossing is going
/// to (so a hold or a velocity stream never turns a half-done flip around): true under water.
pub fn heading_for_water(medium: MediumMode, fb: &Feedback) -> bool {
    use MediumMode as M;
    match medium {
        M::Water | M::EntryFlip | M::EntryDive => true,
        M::Air | M::EntryDecel | M::ExitFlip | M::ExitAccel => false,
        M::Surface => fb.arm_angle_rad > core::f32::consts::FRAC_PI_2,
    }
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

    /// Step `nav` for `seconds` from `fb` in `medium` with a perfect follower (the vehicle is
    /// where the setpoint is) or, `follow` false, a vehicle that stays put; `each(t_s, nav)`
    /// runs before each step (a stream's updates). The setpoints handed out.
    fn stream(
        nav: &mut Navigator,
        fb: &mut Feedback,
        t0_s: f32,
        seconds: f32,
        medium: MediumMode,
        follow: bool,
        mut each: impl FnMut(f32, &mut Navigator),
    ) -> Vec<Setpoint> {
        let cfg = NavConfig::default();
        let cr = table_crossing();
        let k0 = (t0_s * 1e6 / DT_US as f32) as u64;
        let steps = (seconds * 1e6 / DT_US as f32) as u64;
        let mut out = Vec::new();
        for k in k0..k0 + steps {
            each(k as f32 * DT_US as f32 * 1e-6, nav);
            let o = nav.update(k * DT_US, fb, medium, &cfg, &cr, [0.0; 3]);
            if follow {
                fb.velocity_enu_m_s = o.setpoint.velocity_enu_m_s;
                fb.position_enu_m = o.setpoint.position_enu_m;
                fb.euler_rad[2] = o.setpoint.yaw_rad;
            }
            out.push(o.setpoint);
        }
        out
    }

    fn velocity(v: [f32; 3]) -> Task {
        Task::Velocity {
            velocity_enu_m_s: v,
            yaw_rad: 0.0,
            yaw_rate_rad_s: None,
        }
    }

    #[test]
    fn test_velocity_is_clamped_reached_at_the_accel_limit_and_zero_brakes_at_once() {
        let lim = NavConfig::default().velocity_limits;
        let (v_max, a) = (lim.speed_xy_m_s[0], lim.accel_m_s2[0]);
        // GIVEN a stream of 100 m/s east (and a NaN vz, read as 0) flown in air
        let mut nav = Navigator::new();
        nav.set_task(velocity([100.0, 0.0, f32::NAN]));
        let mut fb = fb_at([0.0, 0.0, 3.0]);
        let sps = stream(
            &mut nav,
            &mut fb,
            0.0,
            3.0,
            MediumMode::Air,
            true,
            |_, _| {},
        );
        // THEN it speeds up at the acceleration limit to LIM_VXY_A, no faster, at its altitude
        let v1 = sps[99].velocity_enu_m_s[0];
        assert!((v1 - a).abs() < 0.05, "{v1} after 1 s");
        assert!(sps.iter().all(|s| s.velocity_enu_m_s[0] <= v_max + 1e-4));
        assert!((fb.velocity_enu_m_s[0] - v_max).abs() < 1e-4);
        assert_eq!(fb.position_enu_m[2], 3.0);
        // WHEN zero velocity is commanded
        let x0 = fb.position_enu_m[0];
        nav.update_task(velocity([0.0; 3]));
        let sps = stream(
            &mut nav,
            &mut fb,
            3.0,
            4.0,
            MediumMode::Air,
            true,
            |_, _| {},
        );
        // THEN it brakes at once at the limit and stops within v^2 / (2 a)
        let dv = v_max - sps[9].velocity_enu_m_s[0];
        assert!((dv - 0.1 * a).abs() < 0.01, "slowed by {dv} in 0.1 s");
        let stop_m = fb.position_enu_m[0] - x0;
        assert!(
            stop_m <= v_max * v_max / (2.0 * a) + 0.02,
            "stopped {stop_m} m on"
        );
        assert_eq!(fb.velocity_enu_m_s, [0.0; 3]);
    }

    #[test]
    fn test_velocity_reference_never_runs_ahead_of_a_vehicle_that_does_not_follow() {
        // GIVEN a vehicle held back (it stays at the origin, 2 m up) under a 3 m/s stream
        let mut nav = Navigator::new();
        nav.set_task(velocity([3.0, 0.0, 2.0]));
        let mut fb = fb_at([0.0, 0.0, 2.0]);
        let sps = stream(
            &mut nav,
            &mut fb,
            0.0,
            5.0,
            MediumMode::Air,
            false,
            |_, _| {},
        );
        // THEN the reference stays on the leash, horizontally and vertically
        for s in &sps {
            let [x, y, z] = s.position_enu_m;
            assert!(libm::hypotf(x, y) <= VELOCITY_LEASH_M[0] + 1e-5, "{s:?}");
            assert!((z - 2.0).abs() <= VELOCITY_LEASH_M[0] + 1e-5, "{s:?}");
        }
        // AND under water the water leash and limits hold
        let mut nav = Navigator::new();
        nav.set_task(velocity([3.0, 0.0, 0.0]));
        let mut fb = fb_at([0.0, 0.0, -2.0]);
        let sps = stream(
            &mut nav,
            &mut fb,
            0.0,
            5.0,
            MediumMode::Water,
            false,
            |_, _| {},
        );
        let last = sps.last().unwrap();
        assert!((last.position_enu_m[0] - VELOCITY_LEASH_M[1]).abs() < 1e-5);
        assert!((last.velocity_enu_m_s[0] - 0.6).abs() < 1e-5, "{last:?}");
    }

    #[test]
    fn test_velocity_stream_never_crosses_the_surface() {
        // GIVEN armed floating at the surface (2 cm under it), air configuration
        for v in [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]] {
            let mut nav = Navigator::new();
            nav.set_task(velocity(v));
            let mut fb = fb_at([0.0, 0.0, -0.02]);
            // WHEN a velocity stream starts (still, forward, down)
            let sps = stream(
                &mut nav,
                &mut fb,
                0.0,
                3.0,
                MediumMode::Air,
                true,
                |_, _| {},
            );
            // THEN its reference never goes below the surface: nothing asks for a dive
            assert!(
                sps.iter()
                    .all(|s| s.position_enu_m[2] >= 0.0 && s.velocity_enu_m_s[2] >= 0.0),
                "{v:?}: {:?}",
                sps.iter().find(|s| s.position_enu_m[2] < 0.0)
            );
        }
        // AND a rise under water stops under the surface
        let mut nav = Navigator::new();
        nav.set_task(velocity([0.0, 0.0, 0.5]));
        let mut fb = fb_at([0.0, 0.0, -1.0]);
        let sps = stream(
            &mut nav,
            &mut fb,
            0.0,
            5.0,
            MediumMode::Water,
            true,
            |_, _| {},
        );
        assert!(sps
            .iter()
            .all(|s| s.position_enu_m[2] <= WATER_SIDE_MAX_Z_M));
        assert_eq!(fb.velocity_enu_m_s[2], 0.0);
    }

    #[test]
    fn test_heading_turns_the_short_way_at_the_rate_limit_or_at_the_yaw_rate() {
        let max = NavConfig::default().velocity_limits.yaw_rate_rad_s;
        let deg = |d: f32| d.to_radians();
        // GIVEN facing 170 deg, WHEN asked for -170 deg: THEN through 180, at most NAV_YAWR_MAX
        let mut nav = Navigator::new();
        nav.set_task(Task::Velocity {
            velocity_enu_m_s: [0.0; 3],
            yaw_rad: deg(-170.0),
            yaw_rate_rad_s: None,
        });
        let mut fb = fb_at([0.0, 0.0, 2.0]);
        fb.euler_rad[2] = deg(170.0);
        let sps = stream(
            &mut nav,
            &mut fb,
            0.0,
            2.0,
            MediumMode::Air,
            true,
            |_, _| {},
        );
        let mut prev = deg(170.0);
        for s in &sps {
            let step = wrap_pi(s.yaw_rad - prev);
            assert!((0.0..=max * 0.01 + 1e-5).contains(&step), "turned {step}");
            assert!(
                s.yaw_rad.abs() >= deg(170.0) - 1e-4,
                "the long way: {}",
                s.yaw_rad
            );
            prev = s.yaw_rad;
        }
        assert!((wrap_pi(fb.euler_rad[2] - deg(-170.0))).abs() < 1e-4);
        // AND a 90 deg step from 0 settles at 90 deg (not 270 the other way)
        let mut nav = Navigator::new();
        nav.set_task(Task::Velocity {
            velocity_enu_m_s: [0.0; 3],
            yaw_rad: deg(90.0),
            yaw_rate_rad_s: None,
        });
        fb.euler_rad[2] = 0.0;
        let sps = stream(
            &mut nav,
            &mut fb,
            0.0,
            4.0,
            MediumMode::Air,
            true,
            |_, _| {},
        );
        assert!(sps
            .iter()
            .all(|s| (0.0..=deg(90.0) + 1e-5).contains(&s.yaw_rad)));
        // (at rest at the end: the last steps turn by less and less)
        let last: Vec<f32> = sps
            .windows(2)
            .map(|w| w[1].yaw_rad - w[0].yaw_rad)
            .collect();
        let end = last.iter().rposition(|d| *d > 0.0).unwrap();
        assert!(last[end] < 0.1 * max * 0.01, "last turn {}", last[end]);
        assert!((fb.euler_rad[2] - deg(90.0)).abs() < 1e-5);
        // AND a yaw rate turns at it: -30 deg/s (clockwise) for 2 s is -60 deg
        let mut nav = Navigator::new();
        nav.set_task(Task::Velocity {
            velocity_enu_m_s: [1.0, 0.0, 0.0],
            yaw_rad: 0.0,
            yaw_rate_rad_s: Some(deg(-30.0)),
        });
        fb.euler_rad[2] = 0.0;
        stream(
            &mut nav,
            &mut fb,
            0.0,
            2.0,
            MediumMode::Air,
            true,
            |_, _| {},
        );
        // (less the ramp up to the rate: 30 deg/s in 2/3 s, 10 deg)
        assert!(
            (fb.euler_rad[2] - deg(-50.0)).abs() < 0.01,
            "{}",
            fb.euler_rad[2]
        );
    }

    #[test]
    fn test_track_follows_a_streamed_moving_target_without_lag() {
        // GIVEN a target 3 m behind the vehicle, moving east at 1.55 m/s, streamed at 10 Hz
        let (v, p0) = (1.55, [3.0, 0.0, 2.0]);
        let mut nav = Navigator::new();
        let mut fb = fb_at([0.0, 0.0, 2.0]);
        let target = |t: f32| [p0[0] + v * t, p0[1], p0[2]];
        let mut next_s = 0.0;
        let sps = stream(
            &mut nav,
            &mut fb,
            0.0,
            12.0,
            MediumMode::Air,
            true,
            |t, nav| {
                if t >= next_s {
                    next_s += 0.1;
                    nav.update_task(Task::Track {
                        target_enu_m: target(t),
                        velocity_enu_m_s: [v, 0.0, 0.0],
                        yaw_rad: 0.0,
                        yaw_rate_rad_s: None,
                    });
                }
            },
        );
        // THEN it catches up (faster than the target, within LIM_VXY_A) and then flies on it
        let fastest = sps
            .iter()
            .map(|s| s.velocity_enu_m_s[0])
            .fold(0.0, f32::max);
        assert!(fastest > v + 0.5 && fastest <= 3.5 + 1e-4, "{fastest}");
        let lag = target(12.0 - 0.01)[0] - fb.position_enu_m[0];
        assert!(lag.abs() < 0.02, "{lag} m behind");
        assert!((fb.velocity_enu_m_s[0] - v).abs() < 0.02);
        // AND a target across the surface is flown to the way a go-to crosses
        let mut nav = Navigator::new();
        nav.set_task(Task::Track {
            target_enu_m: [0.0, 0.0, -2.0],
            velocity_enu_m_s: [0.0; 3],
            yaw_rad: 0.0,
            yaw_rate_rad_s: None,
        });
        let mut fb = fb_at([0.0, 0.0, 2.0]);
        let sps = stream(
            &mut nav,
            &mut fb,
            0.0,
            1.0,
            MediumMode::Air,
            false,
            |_, _| {},
        );
        assert_eq!(sps.last().unwrap().position_enu_m, [0.0, 0.0, -2.0]);
    }
}
