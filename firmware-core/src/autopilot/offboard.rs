//! Offboard setpoints: SET_POSITION_TARGET_LOCAL_NED and SET_POSITION_TARGET_GLOBAL_INT read
//! into a navigator [`Task`] (position target with optional velocity feed-forward, or a pure
//! velocity), converted from NED / lat-lon through [`crate::link::frames`]. They are followed in
//! Offboard mode; the latest one is remembered so switching to Offboard uses it at once.
//! Accelerations, forces and yaw rates are ignored.

// Ground stations still send the legacy commands, frames and messages (SET_MODE, PING,
// GET_HOME_POSITION, *_INT frames); they must be understood.
#![allow(deprecated)]

use super::flight_mode::FlightMode;
use super::navigator::Task;
use super::Autopilot;
use crate::link::frames;
use crate::text;
use mavlink::dialects::common::*;

type Mask = PositionTargetTypemask;

/// How a setpoint's fields are to be read.
struct Fields {
    pos: Option<[f32; 3]>,
    vel: Option<[f32; 3]>,
    yaw_ned: Option<f32>,
}

fn fields(mask: Mask, pos: [f32; 3], vel: [f32; 3], yaw: f32) -> Fields {
    let pos_ignored = mask.intersects(
        Mask::POSITION_TARGET_TYPEMASK_X_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_Z_IGNORE,
    );
    let vel_ignored = mask.intersects(
        Mask::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_VZ_IGNORE,
    );
    let finite = |v: &[f32; 3]| v.iter().all(|c| c.is_finite());
    Fields {
        pos: (!pos_ignored && finite(&pos)).then_some(pos),
        vel: (!vel_ignored && finite(&vel)).then_some(vel),
        yaw_ned: (!mask.contains(Mask::POSITION_TARGET_TYPEMASK_YAW_IGNORE) && yaw.is_finite())
            .then_some(yaw),
    }
}

/// Rotate a (north, east) pair by the vehicle heading (body-yaw frames) [rad, NED].
fn rotate_ne(v: [f32; 3], heading_rad: f32) -> [f32; 3] {
    let (s, c) = (libm::sinf(heading_rad), libm::cosf(heading_rad));
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

impl Autopilot {
    pub(super) fn on_local_setpoint(
        &mut self,
        link_now: u64,
        sp: &SET_POSITION_TARGET_LOCAL_NED_DATA,
    ) {
        let f = fields(
            sp.type_mask,
            [sp.x, sp.y, sp.z],
            [sp.vx, sp.vy, sp.vz],
            sp.yaw,
        );
        let fb = self.feedback();
        let pos_ned_now = frames::enu_to_ned(fb.position_enu_m);
        let heading = frames::euler_enu_flu_to_ned_frd(fb.euler_rad)[2];
        let (pos_ned, vel_ned) = match sp.coordinate_frame {
            MavFrame::MAV_FRAME_LOCAL_NED => (f.pos, f.vel),
            MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => (
                f.pos.map(|p| {
                    [
                        pos_ned_now[0] + p[0],
                        pos_ned_now[1] + p[1],
                        pos_ned_now[2] + p[2],
                    ]
                }),
                f.vel,
            ),
            MavFrame::MAV_FRAME_BODY_NED
            | MavFrame::MAV_FRAME_BODY_FRD
            | MavFrame::MAV_FRAME_BODY_OFFSET_NED => (
                f.pos.map(|p| {
                    let r = rotate_ne(p, heading);
                    [
                        pos_ned_now[0] + r[0],
                        pos_ned_now[1] + r[1],
                        pos_ned_now[2] + r[2],
                    ]
                }),
                f.vel.map(|v| rotate_ne(v, heading)),
            ),
            other => {
                self.tx.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!("Offboard: frame {:?} unsupported", other),
                );
                return;
            }
        };
        self.apply_setpoint(
            link_now,
            pos_ned.map(frames::ned_to_enu),
            vel_ned.map(frames::ned_to_enu),
            f.yaw_ned,
        );
    }

    pub(super) fn on_global_setpoint(
        &mut self,
        link_now: u64,
        sp: &SET_POSITION_TARGET_GLOBAL_INT_DATA,
    ) {
        let f = fields(
            sp.type_mask,
            [sp.lat_int as f32, sp.lon_int as f32, sp.alt],
            [sp.vx, sp.vy, sp.vz],
            sp.yaw,
        );
        let up_m = match sp.coordinate_frame {
            MavFrame::MAV_FRAME_GLOBAL_INT | MavFrame::MAV_FRAME_GLOBAL => {
                sp.alt - self.origin.alt_amsl_m
            }
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT => sp.alt,
            other => {
                self.tx.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!("Offboard: frame {:?} unsupported", other),
                );
                return;
            }
        };
        let pos = match f.pos {
            Some(_) => {
                let (lat, lon) = (sp.lat_int as f64 * 1e-7, sp.lon_int as f64 * 1e-7);
                if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
                    self.tx.statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        text!("Offboard: latitude/longitude {:.5}/{:.5} invalid", lat, lon),
                    );
                    return;
                }
                let mut p = self.origin.to_local_enu(lat, lon, self.origin.alt_amsl_m);
                p[2] = up_m;
                Some(p)
            }
            None => None,
        };
        self.apply_setpoint(link_now, pos, f.vel.map(frames::ned_to_enu), f.yaw_ned);
    }

    /// Check a setpoint against the limits, remember it, and follow it in Offboard mode.
    fn apply_setpoint(
        &mut self,
        link_now: u64,
        pos_enu: Option<[f32; 3]>,
        vel_enu: Option<[f32; 3]>,
        yaw_ned: Option<f32>,
    ) {
        let yaw_rad = match (yaw_ned, self.navigator.task()) {
            (Some(y), _) => frames::yaw_ned_to_enu(y),
            (None, Task::Goto { yaw_rad, .. }) | (None, Task::Velocity { yaw_rad, .. }) => yaw_rad,
            (None, _) => self.yaw_now(),
        };
        let task = match (pos_enu, vel_enu) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_typemask_position_only_and_velocity_only() {
        let pos_only = Mask::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_VZ_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
        let f = fields(pos_only, [1.0, 2.0, -3.0], [9.0; 3], 0.5);
        assert_eq!(f.pos, Some([1.0, 2.0, -3.0]));
        assert_eq!(f.vel, None);
        assert_eq!(f.yaw_ned, Some(0.5));
        let vel_only = Mask::POSITION_TARGET_TYPEMASK_X_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_Z_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_YAW_IGNORE;
        let f = fields(vel_only, [f32::NAN; 3], [1.0, 0.0, 0.0], 0.5);
        assert_eq!(f.pos, None);
        assert_eq!(f.vel, Some([1.0, 0.0, 0.0]));
        assert_eq!(f.yaw_ned, None);
    }

    #[test]
    fn test_body_frame_rotates_by_heading() {
        // Facing east (heading 90 deg), 1 m forward is 1 m east.
        let r = rotate_ne([1.0, 0.0, 0.0], core::f32::consts::FRAC_PI_2);
        assert!(r[0].abs() < 1e-6 && (r[1] - 1.0).abs() < 1e-6, "{r:?}");
    }
}
