//! Offboard setpoints' wire side: SET_POSITION_TARGET_LOCAL_NED and
//! SET_POSITION_TARGET_GLOBAL_INT read into one [`Setpoint`] in local ENU from the origin
//! (position, velocity feed-forward, ENU yaw), each part present when the type mask uses it.
//! The mask is what says "not set" here: a used field that is NaN or +-Inf refuses the whole
//! setpoint (as does a yaw beyond one turn), with the reason for a STATUSTEXT. Offset and body
//! frames are resolved against the vehicle's position and heading at arrival. Accelerations and
//! forces are ignored; a yaw rate is read when the mask uses it and not the yaw (MAVSDK's
//! `set_velocity_body` yawspeed), and must be a number too.

// The *_INT and plain global frames are deprecated in MAVLink but still sent; they must be
// understood.
#![allow(deprecated)]

use crate::frames::{self, GeoOrigin};
use crate::link::text::Text;
use crate::number::{heading_ok, Num};
use crate::text;
use mavlink::dialects::common::{
    AttitudeTargetTypemask, MavFrame, PositionTargetTypemask, SET_ATTITUDE_TARGET_DATA,
    SET_POSITION_TARGET_GLOBAL_INT_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA,
};

type Mask = PositionTargetTypemask;

/// An offboard setpoint, local ENU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Target position from the origin [m].
    pub position_enu_m: Option<[f32; 3]>,
    /// Velocity [m/s].
    pub velocity_enu_m_s: Option<[f32; 3]>,
    /// Heading (paper ENU yaw, from east counter-clockwise) [rad].
    pub yaw_rad: Option<f32>,
    /// Yaw rate (ENU, counter-clockwise) [rad/s], when the yaw is not given.
    pub yaw_rate_rad_s: Option<f32>,
}

/// How a setpoint's fields are to be read (still in the message's frame).
#[derive(Debug)]
struct Fields {
    pos: Option<[f32; 3]>,
    vel: Option<[f32; 3]>,
    yaw_ned: Option<f32>,
    yaw_rate_ned: Option<f32>,
}

fn fields(
    mask: Mask,
    pos: [f32; 3],
    vel: [f32; 3],
    yaw: f32,
    yaw_rate: f32,
) -> Result<Fields, Text> {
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
    let used = |what: &str, v: [f32; 3], ignored: bool| -> Result<Option<[f32; 3]>, Text> {
        if ignored {
            return Ok(None);
        }
        match v.iter().find(|c| !c.is_finite()) {
            Some(bad) => Err(text!("Offboard: {} {} not a number", what, Num(*bad))),
            None => Ok(Some(v)),
        }
    };
    let yaw_ned = if mask.contains(Mask::POSITION_TARGET_TYPEMASK_YAW_IGNORE) {
        None
    } else if yaw.is_finite() && heading_ok(yaw) {
        Some(yaw)
    } else {
        return Err(text!("Offboard: yaw {} rad not a heading", Num(yaw)));
    };
    // A yaw rate counts only without a yaw (with one, the heading is the target).
    let yaw_rate_ned =
        if yaw_ned.is_some() || mask.contains(Mask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE) {
            None
        } else if yaw_rate.is_finite() {
            Some(yaw_rate)
        } else {
            return Err(text!(
                "Offboard: yaw rate {} rad/s not a number",
                Num(yaw_rate)
            ));
        };
    Ok(Fields {
        pos: used("position", pos, pos_ignored)?,
        vel: used("velocity", vel, vel_ignored)?,
        yaw_ned,
        yaw_rate_ned,
    })
}

/// Rotate a (north, east) pair by the vehicle heading (body-yaw frames) [rad, NED].
fn rotate_ne(v: [f32; 3], heading_rad: f32) -> [f32; 3] {
    let (s, c) = (libm::sinf(heading_rad), libm::cosf(heading_rad));
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

/// SET_POSITION_TARGET_LOCAL_NED, with the vehicle at `position_enu_m` and attitude
/// `euler_rad` (paper Euler angles) for the offset and body frames. Err: the warning to send
/// (frame not supported, a used field not a number).
pub fn from_local_ned(
    sp: &SET_POSITION_TARGET_LOCAL_NED_DATA,
    position_enu_m: [f32; 3],
    euler_rad: [f32; 3],
) -> Result<Setpoint, Text> {
    let f = fields(
        sp.type_mask,
        [sp.x, sp.y, sp.z],
        [sp.vx, sp.vy, sp.vz],
        sp.yaw,
        sp.yaw_rate,
    )?;
    let pos_ned_now = frames::enu_to_ned(position_enu_m);
    let heading = frames::euler_enu_flu_to_ned_frd(euler_rad)[2];
    let plus_now = |d: [f32; 3]| {
        [
            pos_ned_now[0] + d[0],
            pos_ned_now[1] + d[1],
            pos_ned_now[2] + d[2],
        ]
    };
    let (pos_ned, vel_ned) = match sp.coordinate_frame {
        MavFrame::MAV_FRAME_LOCAL_NED => (f.pos, f.vel),
        MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => (f.pos.map(plus_now), f.vel),
        MavFrame::MAV_FRAME_BODY_NED
        | MavFrame::MAV_FRAME_BODY_FRD
        | MavFrame::MAV_FRAME_BODY_OFFSET_NED => (
            f.pos.map(|p| plus_now(rotate_ne(p, heading))),
            f.vel.map(|v| rotate_ne(v, heading)),
        ),
        other => return Err(text!("Offboard: frame {:?} unsupported", other)),
    };
    Ok(Setpoint {
        position_enu_m: pos_ned.map(frames::ned_to_enu),
        velocity_enu_m_s: vel_ned.map(frames::ned_to_enu),
        yaw_rad: f.yaw_ned.map(frames::yaw_ned_to_enu),
        // NED yaw rate is clockwise, ENU counter-clockwise.
        yaw_rate_rad_s: f.yaw_rate_ned.map(|r| -r),
    })
}

/// SET_POSITION_TARGET_GLOBAL_INT relative to `origin` (AMSL in the GLOBAL frames, above the
/// home surface in the RELATIVE_ALT ones). Err: the warning to send (frame not supported,
/// a used field not a number, latitude/longitude out of range).
pub fn from_global_int(
    sp: &SET_POSITION_TARGET_GLOBAL_INT_DATA,
    origin: &GeoOrigin,
) -> Result<Setpoint, Text> {
    let f = fields(
        sp.type_mask,
        [sp.lat_int as f32, sp.lon_int as f32, sp.alt],
        [sp.vx, sp.vy, sp.vz],
        sp.yaw,
        sp.yaw_rate,
    )?;
    let up_m = match sp.coordinate_frame {
        MavFrame::MAV_FRAME_GLOBAL_INT | MavFrame::MAV_FRAME_GLOBAL => sp.alt - origin.alt_amsl_m,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT => {
            sp.alt
        }
        other => return Err(text!("Offboard: frame {:?} unsupported", other)),
    };
    let position_enu_m = match f.pos {
        Some(_) => {
            let (lat, lon) = (sp.lat_int as f64 * 1e-7, sp.lon_int as f64 * 1e-7);
            if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
                return Err(text!(
                    "Offboard: latitude/longitude {:.5}/{:.5} invalid",
                    lat,
                    lon
                ));
            }
            let mut p = origin.to_local_enu(lat, lon, origin.alt_amsl_m);
            p[2] = up_m;
            Some(p)
        }
        None => None,
    };
    Ok(Setpoint {
        position_enu_m,
        velocity_enu_m_s: f.vel.map(frames::ned_to_enu),
        yaw_rad: f.yaw_ned.map(frames::yaw_ned_to_enu),
        // NED yaw rate is clockwise, ENU counter-clockwise.
        yaw_rate_rad_s: f.yaw_rate_ned.map(|r| -r),
    })
}

/// An offboard attitude setpoint (SET_ATTITUDE_TARGET), paper Euler angles (ENU/FLU).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeSetpoint {
    /// Roll, pitch, yaw [rad].
    pub euler_rad: [f32; 3],
    /// Collective thrust 0..1 (PX4's normalised thrust, 0.5 hovering).
    pub thrust_share: f32,
}

/// SET_ATTITUDE_TARGET: the quaternion (NED to FRD) and thrust. Err: the warning to send (body
/// rates only, as the mask's ATTITUDE_IGNORE asks, are not flown; a quaternion that is no unit
/// quaternion, a thrust that is no number or outside 0..1, refused). The body rates are ignored.
pub fn from_attitude_target(sp: &SET_ATTITUDE_TARGET_DATA) -> Result<AttitudeSetpoint, Text> {
    if sp
        .type_mask
        .contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)
    {
        return Err(Text::of(
            "Offboard: attitude rate setpoints unsupported (send an attitude)",
        ));
    }
    let [w, x, y, z] = sp.q;
    let norm2 = w * w + x * x + y * y + z * z;
    if !(norm2.is_finite() && (norm2 - 1.0).abs() <= 0.02) {
        return Err(text!(
            "Offboard: attitude quaternion |q|^2 {} not a unit quaternion",
            Num(norm2)
        ));
    }
    let thrust = if sp
        .type_mask
        .contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE)
    {
        return Err(Text::of("Offboard: attitude setpoint without thrust"));
    } else {
        sp.thrust
    };
    if !(0.0..=1.0).contains(&thrust) {
        return Err(text!("Offboard: thrust {} outside 0..1", Num(thrust)));
    }
    let roll = libm::atan2f(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
    let pitch = libm::asinf((2.0 * (w * y - z * x)).clamp(-1.0, 1.0));
    let yaw = libm::atan2f(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
    Ok(AttitudeSetpoint {
        euler_rad: frames::euler_ned_frd_to_enu_flu([roll, pitch, yaw]),
        thrust_share: thrust,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const ORIGIN: GeoOrigin = frames::test_origin(2.0);

    #[test]
    fn test_typemask_position_only_and_velocity_only() {
        let pos_only = Mask::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_VZ_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
        let f = fields(pos_only, [1.0, 2.0, -3.0], [9.0; 3], 0.5, 0.0).unwrap();
        assert_eq!(f.pos, Some([1.0, 2.0, -3.0]));
        assert_eq!(f.vel, None);
        assert_eq!(f.yaw_ned, Some(0.5));
        let vel_only = Mask::POSITION_TARGET_TYPEMASK_X_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_Z_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_YAW_IGNORE;
        let f = fields(vel_only, [f32::NAN; 3], [1.0, 0.0, 0.0], 0.5, 0.0).unwrap();
        assert_eq!(f.pos, None);
        assert_eq!(f.vel, Some([1.0, 0.0, 0.0]));
        assert_eq!(f.yaw_ned, None);
    }

    #[test]
    fn test_used_fields_must_be_numbers_ignored_ones_may_be_anything() {
        let vel_ignored = Mask::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_VZ_IGNORE;
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            // A used position, velocity or yaw that is no number refuses the setpoint, said.
            let why = fields(vel_ignored, [1.0, bad, 0.0], [0.0; 3], 0.0, 0.0).unwrap_err();
            assert!(why.as_str().starts_with("Offboard: position"), "{why:?}");
            let why = fields(Mask::empty(), [0.0; 3], [bad, 0.0, 0.0], 0.0, 0.0).unwrap_err();
            assert!(why.as_str().starts_with("Offboard: velocity"), "{why:?}");
            let why = fields(vel_ignored, [0.0; 3], [0.0; 3], bad, 0.0).unwrap_err();
            assert!(why.as_str().starts_with("Offboard: yaw"), "{why:?}");
            // Ignored by the mask: whatever it holds.
            let f = fields(vel_ignored, [1.0, 2.0, 3.0], [bad; 3], 0.0, 0.0).unwrap();
            assert_eq!((f.pos, f.vel), (Some([1.0, 2.0, 3.0]), None));
        }
        // A yaw beyond a turn is no heading; huge positions and velocities are numbers (the
        // target limits and the velocity clamp take them up).
        assert!(fields(vel_ignored, [0.0; 3], [0.0; 3], 1e38, 0.0).is_err());
        let f = fields(Mask::empty(), [1e38; 3], [1e38; 3], 1e-40, 0.0).unwrap();
        assert_eq!(
            (f.pos, f.vel, f.yaw_ned),
            (Some([1e38; 3]), Some([1e38; 3]), Some(1e-40))
        );
        // The decoders pass the refusal on.
        let sp = SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: f32::INFINITY,
            ..local(MavFrame::MAV_FRAME_LOCAL_NED, [0.0; 3])
        };
        assert_eq!(
            from_local_ned(&sp, [0.0; 3], [0.0; 3])
                .unwrap_err()
                .as_str(),
            "Offboard: position inf not a number"
        );
    }

    #[test]
    fn test_yaw_rate_read_without_a_yaw_and_must_be_a_number() {
        // MAVSDK set_velocity_body: position, accelerations and yaw ignored, yaw rate used.
        let body_vel = Mask::POSITION_TARGET_TYPEMASK_X_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_Z_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | Mask::POSITION_TARGET_TYPEMASK_YAW_IGNORE;
        let sp = SET_POSITION_TARGET_LOCAL_NED_DATA {
            vx: 1.0,
            yaw_rate: 0.5,
            coordinate_frame: MavFrame::MAV_FRAME_BODY_NED,
            type_mask: body_vel,
            ..Default::default()
        };
        let got = from_local_ned(&sp, [0.0; 3], [0.0; 3]).unwrap();
        // 0.5 rad/s clockwise (NED) is -0.5 rad/s in ENU; no heading target.
        assert_eq!((got.yaw_rad, got.yaw_rate_rad_s), (None, Some(-0.5)));
        for bad in [f32::NAN, f32::INFINITY] {
            let why = from_local_ned(
                &SET_POSITION_TARGET_LOCAL_NED_DATA {
                    yaw_rate: bad,
                    ..sp
                },
                [0.0; 3],
                [0.0; 3],
            )
            .unwrap_err();
            assert!(why.as_str().starts_with("Offboard: yaw rate"), "{why:?}");
        }
        // With a yaw used the heading is the target and the rate is not read (NaN allowed).
        let with_yaw = SET_POSITION_TARGET_LOCAL_NED_DATA {
            yaw_rate: f32::NAN,
            type_mask: body_vel - Mask::POSITION_TARGET_TYPEMASK_YAW_IGNORE,
            ..sp
        };
        let got = from_local_ned(&with_yaw, [0.0; 3], [0.0; 3]).unwrap();
        assert!(got.yaw_rad.is_some() && got.yaw_rate_rad_s.is_none());
    }

    #[test]
    fn test_body_frame_rotates_by_heading() {
        // Facing east (heading 90 deg), 1 m forward is 1 m east.
        let r = rotate_ne([1.0, 0.0, 0.0], core::f32::consts::FRAC_PI_2);
        assert!(r[0].abs() < 1e-6 && (r[1] - 1.0).abs() < 1e-6, "{r:?}");
    }

    fn local(frame: MavFrame, xyz: [f32; 3]) -> SET_POSITION_TARGET_LOCAL_NED_DATA {
        SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: xyz[0],
            y: xyz[1],
            z: xyz[2],
            yaw: 0.0,
            coordinate_frame: frame,
            type_mask: Mask::POSITION_TARGET_TYPEMASK_VX_IGNORE
                | Mask::POSITION_TARGET_TYPEMASK_VY_IGNORE
                | Mask::POSITION_TARGET_TYPEMASK_VZ_IGNORE,
            ..Default::default()
        }
    }

    fn close(a: [f32; 3], b: [f32; 3]) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-5)
    }

    #[test]
    fn test_local_frames_decode_to_enu() {
        let here = [1.0, 2.0, -3.0];
        // Vehicle facing north (ENU yaw pi/2, MAVLink heading 0).
        let north = [0.0, 0.0, core::f32::consts::FRAC_PI_2];
        let ned = local(MavFrame::MAV_FRAME_LOCAL_NED, [10.0, 5.0, 2.0]);
        let sp = from_local_ned(&ned, here, north).unwrap();
        assert_eq!(sp.position_enu_m, Some([5.0, 10.0, -2.0]));
        assert_eq!(sp.velocity_enu_m_s, None);
        // MAVLink heading 0 (north) is ENU yaw pi/2.
        let yaw = sp.yaw_rad.unwrap();
        assert!((yaw - core::f32::consts::FRAC_PI_2).abs() < 1e-6, "{yaw}");
        let offset = local(MavFrame::MAV_FRAME_LOCAL_OFFSET_NED, [1.0, 0.0, -1.0]);
        let p = from_local_ned(&offset, here, north).unwrap().position_enu_m;
        assert!(close(p.unwrap(), [1.0, 3.0, -2.0]), "{p:?}");
        // Body frame facing east: 1 m forward is 1 m east of here.
        let east = [0.0, 0.0, 0.0];
        let body = local(MavFrame::MAV_FRAME_BODY_FRD, [1.0, 0.0, 0.0]);
        let p = from_local_ned(&body, here, east).unwrap().position_enu_m;
        assert!(close(p.unwrap(), [2.0, 2.0, -3.0]), "{p:?}");
        let global = local(MavFrame::MAV_FRAME_GLOBAL_INT, [1.0, 0.0, 0.0]);
        assert_eq!(
            from_local_ned(&global, here, east).unwrap_err().as_str(),
            "Offboard: frame MAV_FRAME_GLOBAL_INT unsupported"
        );
    }

    #[test]
    fn test_global_frames_decode_relative_to_origin() {
        let sp = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: libm::round(ORIGIN.lat_deg * 1e7) as i32,
            lon_int: libm::round(ORIGIN.lon_deg * 1e7) as i32,
            alt: 5.0,
            vx: 1.0,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_INT,
            type_mask: Mask::POSITION_TARGET_TYPEMASK_YAW_IGNORE,
            ..Default::default()
        };
        let got = from_global_int(&sp, &ORIGIN).unwrap();
        // 5 m AMSL with the surface at 2 m is 3 m up; vx north is ENU y.
        assert!(
            close(got.position_enu_m.unwrap(), [0.0, 0.0, 3.0]),
            "{got:?}"
        );
        assert_eq!(got.velocity_enu_m_s, Some([0.0, 1.0, 0.0]));
        assert_eq!(got.yaw_rad, None);
        let rel = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            ..sp
        };
        let p = from_global_int(&rel, &ORIGIN).unwrap().position_enu_m;
        assert_eq!(p.map(|p| p[2]), Some(5.0));
        let bad = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: 950_000_000,
            ..sp
        };
        assert!(from_global_int(&bad, &ORIGIN).is_err());
        let local = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            ..sp
        };
        assert!(from_global_int(&local, &ORIGIN).is_err());
    }

    #[test]
    fn test_attitude_target_decodes_to_enu_and_refuses_what_it_cannot_fly() {
        // MAVSDK set_attitude(roll 20 deg, pitch 0, yaw 90 deg (east), thrust 0.6): rates ignored.
        let sp = SET_ATTITUDE_TARGET_DATA {
            q: frames::quaternion_from_euler([20f32.to_radians(), 0.0, 90f32.to_radians()]),
            thrust: 0.6,
            type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
            ..Default::default()
        };
        let got = from_attitude_target(&sp).unwrap();
        // NED roll 20 deg right is paper roll 20 deg (FLU: about x forward, sign kept by the
        // y/z flips); heading east is ENU yaw 0.
        let e = got.euler_rad;
        assert!((e[0].abs() - 20f32.to_radians()).abs() < 1e-4, "{e:?}");
        assert!(e[1].abs() < 1e-4 && e[2].abs() < 1e-4, "{e:?}");
        assert_eq!(got.thrust_share, 0.6);
        let bad = |f: fn(&mut SET_ATTITUDE_TARGET_DATA)| {
            let mut s = sp.clone();
            f(&mut s);
            from_attitude_target(&s).unwrap_err()
        };
        assert!(bad(|s| s.thrust = f32::NAN).as_str().contains("thrust NaN"));
        assert!(bad(|s| s.thrust = 1.5).as_str().contains("outside 0..1"));
        assert!(bad(|s| s.q[0] = f32::INFINITY)
            .as_str()
            .contains("unit quaternion"));
        assert!(bad(|s| s.q = [0.0; 4]).as_str().contains("unit quaternion"));
        assert!(
            bad(|s| s.type_mask = AttitudeTargetTypemask::from_bits_truncate(128))
                .as_str()
                .contains("rate setpoints unsupported")
        );
    }
}
