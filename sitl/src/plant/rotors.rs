//! Rotors, motors and the arm servo: eqs. (2)-(4), the thrust and torque reversal of eq. (18), the
//! gyroscopic moment, motor lag and saturation, constant-rate arm servo.

use firmware_core::geometry::SIGNS;
use nalgebra::Vector3;

/// The K sign table of eq. (4), from `firmware_core::geometry::SIGNS` (the one table the mixer
/// also uses), widened to f64. The entries are +-1, so the cast is exact.
const K_SIGNS: [[f64; 4]; 4] = {
    let mut out = [[0.0; 4]; 4];
    let mut r = 0;
    while r < 4 {
        let mut c = 0;
        while c < 4 {
            out[r][c] = SIGNS[r][c] as f64;
            c += 1;
        }
        r += 1;
    }
    out
};

/// U = K [O1 O2 O3 O4]^T, eqs. (3)-(4), with O_i the (thrust-factor weighted) squared speeds:
/// U1 = kT sum, U2 = U3 = sqrt(2)/2 kT l (signed sums), U4 = kQ (signed sum).
#[inline]
pub fn control_effort(kt: f64, kq: f64, moment_arm_m: f64, omega_sq: &[f64; 4]) -> [f64; 4] {
    let row = |r: usize| {
        K_SIGNS[r][0] * omega_sq[0]
            + K_SIGNS[r][1] * omega_sq[1]
            + K_SIGNS[r][2] * omega_sq[2]
            + K_SIGNS[r][3] * omega_sq[3]
    };
    [
        kt * row(0),
        kt * moment_arm_m * row(1),
        kt * moment_arm_m * row(2),
        kq * row(3),
    ]
}

/// Thrust force and rotor moment in the body frame: F_m = cos(alpha) (0, 0, U1),
/// M_m = cos(alpha) (U2, U3, U4) (eq. 18: both reverse when the arms have turned).
/// Takes cos(alpha), computed once per arm angle by the caller.
#[inline]
pub fn rotor_wrench(u: &[f64; 4], cos_arm: f64) -> (Vector3<f64>, Vector3<f64>) {
    let c = cos_arm;
    (
        Vector3::new(0.0, 0.0, c * u[0]),
        Vector3::new(c * u[1], c * u[2], c * u[3]),
    )
}

/// Omega_r = O1 - O2 + O3 - O4 (the yaw row of K), rotor speeds not squared.
#[inline]
pub fn net_rotor_speed(omega_rad_s: &[f64; 4]) -> f64 {
    K_SIGNS[3][0] * omega_rad_s[0]
        + K_SIGNS[3][1] * omega_rad_s[1]
        + K_SIGNS[3][2] * omega_rad_s[2]
        + K_SIGNS[3][3] * omega_rad_s[3]
}

/// Gyroscopic moment on the body, M_gyro = w_b x (0, 0, cos(alpha) Jr Omega_r) (spec sign, from K:
/// the rotors' angular momentum is -cos(alpha) Jr Omega_r z_b and the moment is -w_b x H_r).
/// Takes cos(alpha).
#[inline]
pub fn gyro_moment(
    rates_body_rad_s: &Vector3<f64>,
    jr_kg_m2: f64,
    omega_rad_s: &[f64; 4],
    cos_arm: f64,
) -> Vector3<f64> {
    let h = cos_arm * jr_kg_m2 * net_rotor_speed(omega_rad_s);
    // w x (0, 0, h) = (q h, -p h, 0), without the products with the zeros.
    let w = rates_body_rad_s;
    Vector3::new(w.y * h, -(w.x * h), 0.0)
}

/// A rotor speed command limited to [0, Omega_max]; NaN counts as 0 (never poisons the state).
#[inline]
pub fn clamp_omega(cmd_rad_s: f64, omega_max_rad_s: f64) -> f64 {
    if cmd_rad_s > omega_max_rad_s {
        omega_max_rad_s
    } else if cmd_rad_s > 0.0 {
        cmd_rad_s
    } else {
        0.0
    }
}

/// exp(-t / tau_m): the fraction of a speed error left after t; tau_m = 0 (ideal) gives 0.
#[inline]
pub fn lag_decay(t_s: f64, motor_lag_s: f64) -> f64 {
    if motor_lag_s > 0.0 {
        (-t_s / motor_lag_s).exp()
    } else {
        0.0
    }
}

/// Exact solution of the first-order lag d Omega/dt = (cmd - Omega) / tau_m for a command held
/// constant: Omega(t) = cmd + (Omega_0 - cmd) exp(-t / tau_m). Exact at any step size.
#[inline]
pub fn lagged_omega(omega0_rad_s: f64, cmd_rad_s: f64, decay: f64) -> f64 {
    cmd_rad_s + (omega0_rad_s - cmd_rad_s) * decay
}

/// The arm angle after turning at most `max_turn_rad` from `alpha0` toward `cmd` (constant servo
/// rate, stops exactly on the command: the exact solution of the servo ODE). Within one part in
/// 1e9 of the turn it snaps to the command, so rounding of the accumulated angle cannot add a
/// step to the nominal flip time.
#[inline]
pub fn arm_toward(alpha0_rad: f64, cmd_rad: f64, max_turn_rad: f64) -> f64 {
    let d = cmd_rad - alpha0_rad;
    if d.abs() <= max_turn_rad * (1.0 + 1e-9) {
        cmd_rad
    } else {
        alpha0_rad + max_turn_rad.copysign(d)
    }
}

/// An arm command limited to [0, pi]; NaN holds the current angle.
#[inline]
pub fn clamp_arm(cmd_rad: f64, current_rad: f64) -> f64 {
    if cmd_rad.is_nan() {
        current_rad
    } else {
        cmd_rad.clamp(0.0, std::f64::consts::PI)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn k_table_is_the_firmware_one() {
        for (row64, row32) in K_SIGNS.iter().zip(SIGNS.iter()) {
            for (a, b) in row64.iter().zip(row32) {
                assert_eq!(*a, *b as f64);
            }
        }
    }

    #[test]
    fn effort_of_equal_speeds_is_pure_thrust() {
        let u = control_effort(2.0, 3.0, 0.5, &[4.0; 4]);
        assert_eq!(u, [32.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn effort_rows_follow_eq_4() {
        // Only motor 1: U = (kT, a kT, a kT, kQ) O1 (first column of K is all +1).
        let u = control_effort(2.0, 3.0, 0.5, &[1.0, 0.0, 0.0, 0.0]);
        assert_eq!(u, [2.0, 1.0, 1.0, 3.0]);
        // Only motor 2: column (+1, -1, +1, -1).
        let u = control_effort(2.0, 3.0, 0.5, &[0.0, 1.0, 0.0, 0.0]);
        assert_eq!(u, [2.0, -1.0, 1.0, -3.0]);
        // Only motor 3: column (+1, -1, -1, +1).
        let u = control_effort(2.0, 3.0, 0.5, &[0.0, 0.0, 1.0, 0.0]);
        assert_eq!(u, [2.0, -1.0, -1.0, 3.0]);
    }

    #[test]
    fn wrench_reverses_with_the_arms() {
        let u = [10.0, 1.0, 2.0, 3.0];
        let (f0, m0) = rotor_wrench(&u, 1.0);
        let (f1, m1) = rotor_wrench(&u, PI.cos());
        assert_eq!(f0, Vector3::new(0.0, 0.0, 10.0));
        assert_eq!(m0, Vector3::new(1.0, 2.0, 3.0));
        assert!((f1 + f0).norm() < 1e-12);
        assert!((m1 + m0).norm() < 1e-12);
        let (fh, _) = rotor_wrench(&u, (PI / 2.0).cos());
        assert!(fh.z.abs() < 1e-12);
    }

    #[test]
    fn gyro_sign_follows_k() {
        // Rotor 1 alone spinning, body pitching at q > 0: M = w x (0,0,Jr O1) = (q Jr O1, 0, 0).
        let m = gyro_moment(
            &Vector3::new(0.0, 2.0, 0.0),
            0.5,
            &[10.0, 0.0, 0.0, 0.0],
            1.0,
        );
        assert_eq!(m, Vector3::new(10.0, 0.0, 0.0));
        let m = gyro_moment(
            &Vector3::new(0.0, 2.0, 0.0),
            0.5,
            &[10.0, 0.0, 0.0, 0.0],
            PI.cos(),
        );
        assert!((m.x + 10.0).abs() < 1e-12);
        // Balanced rotors: no gyroscopic moment.
        let m = gyro_moment(&Vector3::new(1.0, 2.0, 3.0), 0.5, &[10.0; 4], 1.0);
        assert_eq!(m, Vector3::zeros());
    }

    #[test]
    fn clamp_and_lag() {
        assert_eq!(clamp_omega(-5.0, 100.0), 0.0);
        assert_eq!(clamp_omega(f64::NAN, 100.0), 0.0);
        assert_eq!(clamp_omega(500.0, 100.0), 100.0);
        assert_eq!(clamp_omega(50.0, 100.0), 50.0);
        assert_eq!(lag_decay(0.001, 0.0), 0.0);
        assert_eq!(lagged_omega(10.0, 50.0, lag_decay(0.001, 0.0)), 50.0);
        let d = lag_decay(0.02, 0.02);
        assert!((lagged_omega(0.0, 100.0, d) - 100.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-12);
    }

    #[test]
    fn arm_turns_at_constant_rate_and_stops_on_target() {
        assert_eq!(arm_toward(0.0, PI, 0.1), 0.1);
        assert_eq!(arm_toward(PI, 0.0, 0.1), PI - 0.1);
        assert_eq!(arm_toward(3.1, PI, 0.1), PI);
        assert_eq!(arm_toward(1.0, 1.0, 0.0), 1.0);
        assert_eq!(clamp_arm(4.0, 1.0), PI);
        assert_eq!(clamp_arm(-1.0, 1.0), 0.0);
        assert_eq!(clamp_arm(f64::NAN, 1.0), 1.0);
    }
}
