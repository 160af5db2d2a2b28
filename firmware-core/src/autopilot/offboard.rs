//! Offboard setpoints: SET_POSITION_TARGET_LOCAL_NED and SET_POSITION_TARGET_GLOBAL_INT, decoded
//! into local ENU by [`crate::link::setpoint`], become a navigator [`Task`] (a position target:
//! Goto; a position with a velocity: Track, the moving target; a pure velocity: Velocity, with
//! a yaw or a yaw rate), checked against the limits. They are followed in Offboard mode;
//! entering it holds until the next setpoint, and how long the stream has been silent is what
//! the offboard failsafe watches. A setpoint with a used field that is no number is refused (a
//! STATUSTEXT, the stream not fed); a velocity beyond the vehicle's speed limits (`LIM_V*`) or a
//! yaw rate beyond `NAV_YAWR_MAX` is clamped to them, said once per run of clamped setpoints.

use super::guidance::check_target;
use super::navigator::Task;
use crate::flight::{AttitudeTarget, MediumMode};
use crate::link::outbox::Outbox;
use crate::link::setpoint::{AttitudeSetpoint, Setpoint};
use crate::link::text::Text;
use crate::params::nav::NavConfig;
use crate::text;
use mavlink::dialects::common::MavSeverity;

/// The setpoint stream's timing (link time).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Offboard {
    /// Link time of the last accepted SET_POSITION_TARGET_* since entering Offboard [us].
    last_setpoint_us: Option<u64>,
    /// Link time Offboard mode was entered [us].
    entered_us: u64,
    /// The last velocity setpoint was beyond the limits (its clamping was said).
    clamping: bool,
    /// The attitude + thrust being flown (SET_ATTITUDE_TARGET; a position or velocity
    /// setpoint, or entering the mode, ends it).
    attitude: Option<AttitudeTarget>,
    /// The last attitude setpoint was refused for the medium or clamped to the tilt limit
    /// (said once per run).
    attitude_said: bool,
}

impl Offboard {
    /// No setpoint yet.
    pub(super) const fn new() -> Self {
        Self {
            last_setpoint_us: None,
            entered_us: 0,
            clamping: false,
            attitude: None,
            attitude_said: false,
        }
    }

    /// Offboard mode entered at link time `link_now`: the setpoint timeout counts from now.
    pub(super) fn enter(&mut self, link_now: u64) {
        self.entered_us = link_now;
        self.last_setpoint_us = None;
        self.attitude = None;
    }

    /// The attitude + thrust to fly, if the stream's last setpoint was one.
    pub(super) fn attitude(&self) -> Option<AttitudeTarget> {
        self.attitude
    }

    /// A decoded SET_ATTITUDE_TARGET at link time `link_now` with the controller in `medium`:
    /// flown in AIR only (the rotors above the arms push up, thrust is a share of what they
    /// give); under water, in the layer's crossing modes and in the fallback it is refused with
    /// a STATUSTEXT (said once per run) and does not feed the stream, so the offboard failsafe
    /// holds with its reason. A roll or pitch beyond `tilt_rad` (LIM_TILT_A) is flown at it,
    /// said once. The yaw to turn to (rate-limited by the navigator) when accepted.
    pub(super) fn accept_attitude(
        &mut self,
        link_now: u64,
        decoded: Result<AttitudeSetpoint, Text>,
        medium: MediumMode,
        tilt_rad: f32,
        tx: &mut Outbox,
    ) -> Option<f32> {
        let sp = match decoded {
            Ok(sp) => sp,
            Err(why) => {
                tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, why);
                return None;
            }
        };
        if medium != MediumMode::Air {
            if !self.attitude_said {
                tx.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!(
                        "Offboard: attitude setpoints refused in {} (air only: under water the thrust pushes down)",
                        medium.name()
                    ),
                );
            }
            self.attitude_said = true;
            self.attitude = None;
            return None;
        }
        let [roll, pitch, yaw] = sp.euler_rad;
        let tilted = libm::fabsf(roll) > tilt_rad || libm::fabsf(pitch) > tilt_rad;
        if tilted && !self.attitude_said {
            tx.statustext(
                MavSeverity::MAV_SEVERITY_INFO,
                text!(
                    "Offboard: attitude held within LIM_TILT_A {:.0} deg",
                    tilt_rad.to_degrees()
                ),
            );
        }
        self.attitude_said = tilted;
        self.attitude = Some(AttitudeTarget {
            roll_pitch_rad: [roll, pitch],
            thrust_share: sp.thrust_share,
        });
        self.last_setpoint_us = Some(link_now);
        Some(yaw)
    }

    /// Link time the stream was last fed: the last setpoint, or entering the mode [us].
    pub(super) fn fed_since_us(&self) -> u64 {
        self.last_setpoint_us.unwrap_or(self.entered_us)
    }

    /// A decoded setpoint at link time `link_now` (or why it could not be decoded: a
    /// STATUSTEXT WARNING): the task it asks for, once checked against the limits. Yaw not
    /// given keeps the yaw of the `current` task (or `yaw_now`); a position target flies at
    /// `speed_m_s` (DO_CHANGE_SPEED) if set.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn accept(
        &mut self,
        link_now: u64,
        decoded: Result<Setpoint, Text>,
        current: Task,
        yaw_now: f32,
        speed_m_s: Option<f32>,
        cfg: &NavConfig,
        tx: &mut Outbox,
    ) -> Option<Task> {
        let sp = match decoded {
            Ok(sp) => sp,
            Err(why) => {
                tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, why);
                return None;
            }
        };
        let yaw_rad = match (sp.yaw_rad, current) {
            (Some(y), _) => y,
            (None, Task::Goto { yaw_rad, .. })
            | (None, Task::Velocity { yaw_rad, .. })
            | (None, Task::Track { yaw_rad, .. }) => yaw_rad,
            (None, _) => yaw_now,
        };
        if let Some(v) = sp.velocity_enu_m_s {
            let lim = &cfg.velocity_limits;
            let [xy, up, down] = lim.widest_m_s();
            let over = libm::hypotf(v[0], v[1]) > xy
                || v[2] > up
                || -v[2] > down
                || sp
                    .yaw_rate_rad_s
                    .is_some_and(|w| libm::fabsf(w) > lim.yaw_rate_rad_s);
            if over && !self.clamping {
                tx.statustext(
                    MavSeverity::MAV_SEVERITY_INFO,
                    text!(
                        "Offboard: velocity clamped to {}/{}/{} m/s, {:.0} deg/s (LIM_V*, NAV_YAWR_MAX)",
                        xy,
                        up,
                        down,
                        lim.yaw_rate_rad_s.to_degrees()
                    ),
                );
            }
            self.clamping = over;
        }
        let task = match (sp.position_enu_m, sp.velocity_enu_m_s) {
            (Some(p), v) => {
                if let Err(why) = check_target(p, cfg) {
                    tx.statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        text!("Offboard target refused: {}", why.as_str()),
                    );
                    return None;
                }
                match v {
                    Some(v) => Task::Track {
                        target_enu_m: p,
                        velocity_enu_m_s: v,
                        yaw_rad,
                        yaw_rate_rad_s: sp.yaw_rate_rad_s,
                    },
                    None => Task::Goto {
                        target_enu_m: p,
                        yaw_rad,
                        speed_m_s,
                    },
                }
            }
            (None, Some(v)) => Task::Velocity {
                velocity_enu_m_s: v,
                yaw_rad,
                yaw_rate_rad_s: sp.yaw_rate_rad_s,
            },
            (None, None) => return None,
        };
        self.last_setpoint_us = Some(link_now);
        self.attitude = None;
        Some(task)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamStore;

    fn cfg() -> NavConfig {
        NavConfig::from_params(&ParamStore::new())
    }

    fn position(p: [f32; 3]) -> Result<Setpoint, Text> {
        Ok(Setpoint {
            position_enu_m: Some(p),
            velocity_enu_m_s: None,
            yaw_rad: None,
            yaw_rate_rad_s: None,
        })
    }

    #[test]
    fn test_entered_position_setpoint_becomes_goto_and_feeds_the_stream() {
        // GIVEN Offboard entered at 5 s
        let mut o = Offboard::new();
        let mut tx = Outbox::new(1, 1);
        o.enter(5_000_000);
        assert_eq!(o.fed_since_us(), 5_000_000);
        // WHEN a position target without yaw arrives at 6 s while a Goto faces 1 rad
        let current = Task::Goto {
            target_enu_m: [0.0; 3],
            yaw_rad: 1.0,
            speed_m_s: None,
        };
        let t = o.accept(
            6_000_000,
            position([1.0, 2.0, 3.0]),
            current,
            0.0,
            Some(2.0),
            &cfg(),
            &mut tx,
        );
        // THEN it is a Goto there, at the override speed, keeping the yaw; the stream is fed
        assert_eq!(
            t,
            Some(Task::Goto {
                target_enu_m: [1.0, 2.0, 3.0],
                yaw_rad: 1.0,
                speed_m_s: Some(2.0)
            })
        );
        assert_eq!(o.fed_since_us(), 6_000_000);
        assert!(tx.is_empty());
    }

    #[test]
    fn test_entered_target_beyond_depth_limit_refused_and_not_fed() {
        // GIVEN Offboard entered at 0
        let mut o = Offboard::new();
        let mut tx = Outbox::new(1, 1);
        // WHEN a target 50 m deep arrives
        let t = o.accept(
            1_000,
            position([0.0, 0.0, -50.0]),
            Task::Idle,
            0.5,
            None,
            &cfg(),
            &mut tx,
        );
        // THEN refused with a reason, and the stream still counts as silent
        assert_eq!(t, None);
        assert_eq!(o.fed_since_us(), 0);
        assert!(tx.drain_texts()[0].starts_with("Offboard target refused: depth 50.0 m"));
    }

    #[test]
    fn test_entered_velocity_or_undecodable_setpoint() {
        let mut o = Offboard::new();
        let mut tx = Outbox::new(1, 1);
        // WHEN a velocity-only setpoint with no yaw arrives while idle
        let v = Ok(Setpoint {
            position_enu_m: None,
            velocity_enu_m_s: Some([0.5, 0.0, 0.0]),
            yaw_rad: None,
            yaw_rate_rad_s: None,
        });
        // THEN it is a velocity task facing where the vehicle faces
        assert_eq!(
            o.accept(1, v, Task::Idle, 0.25, None, &cfg(), &mut tx),
            Some(Task::Velocity {
                velocity_enu_m_s: [0.5, 0.0, 0.0],
                yaw_rad: 0.25,
                yaw_rate_rad_s: None
            })
        );
        // WHEN one could not be decoded: THEN its reason is said and nothing follows
        let bad = Err(Text::of("frame not supported"));
        assert_eq!(
            o.accept(2, bad, Task::Idle, 0.0, None, &cfg(), &mut tx),
            None
        );
        assert_eq!(tx.drain_texts(), ["frame not supported"]);
        assert_eq!(o.fed_since_us(), 1);
    }

    #[test]
    fn test_entered_position_with_velocity_tracks_and_clamping_is_said_once() {
        let mut o = Offboard::new();
        let mut tx = Outbox::new(1, 1);
        let sp = |v: [f32; 3], rate: Option<f32>| {
            Ok(Setpoint {
                position_enu_m: Some([1.0, 0.0, 2.0]),
                velocity_enu_m_s: Some(v),
                yaw_rad: None,
                yaw_rate_rad_s: rate,
            })
        };
        // WHEN a position with a velocity arrives: THEN a moving target, nothing said
        let t = o.accept(
            1,
            sp([1.5, 0.0, 0.0], None),
            Task::Idle,
            0.0,
            None,
            &cfg(),
            &mut tx,
        );
        assert_eq!(
            t,
            Some(Task::Track {
                target_enu_m: [1.0, 0.0, 2.0],
                velocity_enu_m_s: [1.5, 0.0, 0.0],
                yaw_rad: 0.0,
                yaw_rate_rad_s: None
            })
        );
        assert!(tx.is_empty());
        // WHEN beyond LIM_VXY_A, twice, then a yaw rate beyond NAV_YAWR_MAX after a good one
        for k in 0..2 {
            o.accept(
                2 + k,
                sp([4.0, 0.0, 0.0], None),
                Task::Idle,
                0.0,
                None,
                &cfg(),
                &mut tx,
            );
        }
        // THEN said once per run of clamped setpoints
        let texts = tx.drain_texts();
        assert_eq!(texts.len(), 1, "{texts:?}");
        assert!(texts[0].starts_with("Offboard: velocity clamped to 3.5/3.5/1.5 m/s, 45 deg/s"));
        o.accept(
            4,
            sp([1.0, 0.0, 0.0], None),
            Task::Idle,
            0.0,
            None,
            &cfg(),
            &mut tx,
        );
        o.accept(
            5,
            sp([0.0; 3], Some(2.0)),
            Task::Idle,
            0.0,
            None,
            &cfg(),
            &mut tx,
        );
        assert_eq!(tx.drain_texts().len(), 1);
        // AND a descent beyond LIM_VDN_A (1.5 m/s) counts too, a climb at it does not
        let mut o = Offboard::new();
        o.accept(
            1,
            sp([0.0, 0.0, 3.5], None),
            Task::Idle,
            0.0,
            None,
            &cfg(),
            &mut tx,
        );
        assert!(tx.is_empty());
        o.accept(
            2,
            sp([0.0, 0.0, -2.0], None),
            Task::Idle,
            0.0,
            None,
            &cfg(),
            &mut tx,
        );
        assert_eq!(tx.drain_texts().len(), 1);
    }
}
