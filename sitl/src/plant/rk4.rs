//! Classic fixed-step fourth-order Runge-Kutta on the rigid-body state.

use super::coefficients::Coefficients;
use super::dynamics::{derivative, Actuation, RigidBody, Surroundings};

/// One RK4 step of size h. `act` gives the actuators at the stage times t0, t0 + h/2 and t0 + h
/// (the motor and arm states are solved exactly over the step, see `rotors`, and sampled here).
#[inline(always)]
pub fn rk4_step(
    c: &Coefficients,
    y: &RigidBody,
    act: &[Actuation; 3],
    sur: &Surroundings,
    h: f64,
) -> RigidBody {
    rk4_step_with(y, act, h, |b, a| derivative(c, b, a, sur))
}

/// [`rk4_step`] with any derivative `f(state, actuation)` (the sea's, `waves::derivative`).
#[inline(always)]
pub fn rk4_step_with(
    y: &RigidBody,
    act: &[Actuation; 3],
    h: f64,
    f: impl Fn(&RigidBody, &Actuation) -> RigidBody,
) -> RigidBody {
    let k1 = f(y, &act[0]);
    let k2 = f(&y.add_scaled(&k1, 0.5 * h), &act[1]);
    let k3 = f(&y.add_scaled(&k2, 0.5 * h), &act[1]);
    let k4 = f(&y.add_scaled(&k3, h), &act[2]);
    let h6 = h / 6.0;
    RigidBody {
        position_enu_m: y.position_enu_m
            + (k1.position_enu_m
                + 2.0 * k2.position_enu_m
                + 2.0 * k3.position_enu_m
                + k4.position_enu_m)
                * h6,
        attitude: y.attitude
            + (k1.attitude + k2.attitude * 2.0 + k3.attitude * 2.0 + k4.attitude) * h6,
        velocity_body_m_s: y.velocity_body_m_s
            + (k1.velocity_body_m_s
                + 2.0 * k2.velocity_body_m_s
                + 2.0 * k3.velocity_body_m_s
                + k4.velocity_body_m_s)
                * h6,
        rates_body_rad_s: y.rates_body_rad_s
            + (k1.rates_body_rad_s
                + 2.0 * k2.rates_body_rad_s
                + 2.0 * k3.rates_body_rad_s
                + k4.rates_body_rad_s)
                * h6,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::VehicleParams;
    use nalgebra::{Quaternion, Vector3};

    #[test]
    fn rk4_is_exact_for_constant_acceleration() {
        // Free fall in air from rest: x(t) = x0 - g t^2 / 2 is a quadratic, which RK4 integrates
        // without truncation error.
        let c = Coefficients::new(&VehicleParams::chen2019());
        let mut y = RigidBody {
            position_enu_m: Vector3::new(0.0, 0.0, 10.0),
            attitude: Quaternion::identity(),
            velocity_body_m_s: Vector3::zeros(),
            rates_body_rad_s: Vector3::zeros(),
        };
        let act = [Actuation::new([0.0; 4], 0.0); 3];
        for _ in 0..100 {
            y = rk4_step(&c, &y, &act, &Surroundings::default(), 0.01);
        }
        let expect = 10.0 - 0.5 * 9.81 * 1.0;
        assert!(
            (y.position_enu_m.z - expect).abs() < 1e-12,
            "{}",
            y.position_enu_m.z
        );
    }
}
