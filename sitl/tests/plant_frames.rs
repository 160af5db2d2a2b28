//! The plant's frames (ENU / body FLU, paper Euler angles) against the firmware's one conversion
//! point to MAVLink's (NED / body FRD, `firmware_core::frames`): round trips, and the same
//! physical attitude on both sides.

use firmware_core::frames::{
    enu_to_ned, euler_enu_flu_to_ned_frd, euler_ned_frd_to_enu_flu, flu_to_frd, ned_to_enu,
};
use nalgebra::{Matrix3, Rotation3, Vector3};
use sitl::plant::{euler_to_quaternion, PlantState};

fn grid() -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for i in 0..12 {
        for j in 0..9 {
            for k in 0..12 {
                v.push([
                    -3.0 + 6.0 * i as f64 / 11.0,
                    -1.4 + 2.8 * j as f64 / 8.0,
                    -3.0 + 6.0 * k as f64 / 11.0,
                ]);
            }
        }
    }
    v
}

#[test]
fn test_enu_ned_vectors_round_trip() {
    for v in [[1.0f32, 2.0, 3.0], [-0.5, 0.25, -7.0]] {
        assert_eq!(ned_to_enu(enu_to_ned(v)), v);
        assert_eq!(enu_to_ned(v), [v[1], v[0], -v[2]]);
    }
}

#[test]
fn test_euler_round_trip_through_ned() {
    for e in grid() {
        let e32 = e.map(|x| x as f32);
        let back = euler_ned_frd_to_enu_flu(euler_enu_flu_to_ned_frd(e32));
        for (a, b) in back.iter().zip(e32) {
            let d = (a - b).rem_euclid(std::f32::consts::TAU);
            assert!(d.min(std::f32::consts::TAU - d) < 1e-5, "{e:?} -> {back:?}");
        }
    }
}

/// The NED/FRD attitude the firmware reports is the plant's attitude seen from the other frames:
/// R_ned_frd = P R_enu_flu F, with P: ENU -> NED and F: FRD -> FLU.
#[test]
fn test_plant_attitude_and_firmware_conversion_agree() {
    let p = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let f = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    for e in grid() {
        let r_enu_flu = euler_to_quaternion(e).to_rotation_matrix().into_inner();
        let ned = euler_enu_flu_to_ned_frd(e.map(|x| x as f32)).map(f64::from);
        let r_ned_frd = Rotation3::from_euler_angles(ned[0], ned[1], ned[2]).into_inner();
        assert!((r_ned_frd - p * r_enu_flu * f).abs().max() < 1e-5, "{e:?}");

        // And a body velocity: ENU of the plant, converted, equals NED of the FRD velocity.
        let mut s = PlantState::at_rest(Vector3::zeros(), e);
        s.velocity_body_m_s = Vector3::new(1.0, -2.0, 0.5);
        let v_enu = s.velocity_enu_m_s();
        let v_ned = enu_to_ned([v_enu.x as f32, v_enu.y as f32, v_enu.z as f32]);
        let frd = flu_to_frd([1.0, -2.0, 0.5]).map(f64::from);
        let expect = r_ned_frd * Vector3::from(frd);
        for i in 0..3 {
            assert!((f64::from(v_ned[i]) - expect[i]).abs() < 1e-5);
        }
    }
}
