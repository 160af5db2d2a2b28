//! The mixer: body thrust and moments -> rotor speeds, the inverse of eq. (4)
//! U = K [O1^2 .. O4^2]^T with K = diag(kT, sqrt(2)/2 kT l, sqrt(2)/2 kT l, kQ) * SIGNS
//! ([`crate::geometry::SIGNS`], the one table shared with the plant).
//!
//! - The coefficients are the current medium's: kT(h) = (1 - ks) kT_air + ks kT_water, same for kQ.
//! - Saturation to [0, Omega_max] keeps roll and pitch first: thrust is shifted (and, if that is not
//!   enough, roll/pitch scaled) so the roll/pitch differential fits; yaw gets what is left.
//! - With the arms flipped (alpha = pi) thrust acts along -z_b and every rotor moment reverses
//!   (eq. 18, M_m = cos(alpha) (U2, U3, U4)): [`effort_from_wrench`] divides by cos(alpha).

use crate::geometry::{ARM_FACTOR, SIGNS};
use libm::sqrtf;

/// Smallest |cos(alpha)| at which the rotors are used: mid-flip the thrust has no useful axis.
pub const MIN_ARM_COS: f32 = 0.5;

/// Rotor coefficients of eq. (2) in the current medium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorCoefficients {
    /// kT [N s^2]: thrust per rotor = kT Omega^2.
    pub kt: f32,
    /// kQ [N m s^2]: reaction torque per rotor = kQ Omega^2.
    pub kq: f32,
}

impl RotorCoefficients {
    /// kT(h) = (1 - ks) kT_air + ks kT_water (and kQ alike), ks of eq. (20) clamped to [0, 1].
    pub fn blend(air: &RotorCoefficients, water: &RotorCoefficients, ks: f32) -> Self {
        let ks = if ks.is_finite() {
            ks.clamp(0.0, 1.0)
        } else {
            0.0
        };
        Self {
            kt: (1.0 - ks) * air.kt + ks * water.kt,
            kq: (1.0 - ks) * air.kq + ks * water.kq,
        }
    }
}

/// U1..U4 the rotors must produce for a body-z thrust force and body moments, given the arm angle:
/// U1 = F_z / cos(alpha), (U2, U3, U4) = M / cos(alpha) (eq. 18 inverted). `None` when the arms are
/// mid-flip (|cos(alpha)| < [`MIN_ARM_COS`]) or an input is not finite.
pub fn effort_from_wrench(
    thrust_body_z_n: f32,
    moment_body_n_m: [f32; 3],
    cos_arm: f32,
) -> Option<[f32; 4]> {
    let vals = [
        thrust_body_z_n,
        moment_body_n_m[0],
        moment_body_n_m[1],
        moment_body_n_m[2],
        cos_arm,
    ];
    if !vals.iter().all(|v| v.is_finite()) || cos_arm.abs() < MIN_ARM_COS {
        return None;
    }
    let k = 1.0 / cos_arm;
    Some([
        thrust_body_z_n * k,
        moment_body_n_m[0] * k,
        moment_body_n_m[1] * k,
        moment_body_n_m[2] * k,
    ])
}

/// What one mix produced.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MixOutput {
    /// Rotor speed commands, each in [0, Omega_max] [rad/s].
    pub omega_rad_s: [f32; 4],
    /// U1..U4 those speeds produce (eq. 4 forward) [N, N m, N m, N m].
    pub effort: [f32; 4],
    /// True when a limit changed the request.
    pub saturated: bool,
    /// False when the inputs were refused; the rotors are then stopped.
    pub valid: bool,
}

/// Inverse of eq. (4) with saturation priority.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    arm_length_m: f32,
    omega_max_rad_s: f32,
}

impl Default for Mixer {
    /// Table A1's arm length (0.19 m) and 8500 rpm.
    fn default() -> Self {
        Self {
            arm_length_m: 0.19,
            omega_max_rad_s: 890.118,
        }
    }
}

impl Mixer {
    /// A mixer for arm length `arm_length_m` [m] and rotor speed limit `omega_max_rad_s` [rad/s];
    /// `None` unless both are finite and > 0.
    pub fn new(arm_length_m: f32, omega_max_rad_s: f32) -> Option<Self> {
        let ok = arm_length_m.is_finite()
            && arm_length_m > 0.0
            && omega_max_rad_s.is_finite()
            && omega_max_rad_s > 0.0;
        ok.then_some(Self {
            arm_length_m,
            omega_max_rad_s,
        })
    }

    /// Rotor speed limit [rad/s].
    pub fn omega_max_rad_s(&self) -> f32 {
        self.omega_max_rad_s
    }

    /// Row scale of K: (kT, sqrt(2)/2 kT l, sqrt(2)/2 kT l, kQ).
    fn row_scale(&self, c: &RotorCoefficients) -> [f32; 4] {
        let m = ARM_FACTOR * c.kt * self.arm_length_m;
        [c.kt, m, m, c.kq]
    }

    /// eq. (4) forward: U = K [Omega_i^2].
    pub fn effort(&self, omega_rad_s: [f32; 4], c: &RotorCoefficients) -> [f32; 4] {
        let scale = self.row_scale(c);
        let mut u = [0.0f32; 4];
        for (j, row) in SIGNS.iter().enumerate() {
            let mut acc = 0.0;
            for i in 0..4 {
                acc += row[i] * omega_rad_s[i] * omega_rad_s[i];
            }
            u[j] = scale[j] * acc;
        }
        u
    }

    /// Rotor speeds for the wanted U1..U4 (`effort`), inverse of eq. (4), saturated with priority:
    /// roll/pitch first, then thrust, then yaw. Negative thrust is impossible and becomes the least
    /// thrust that still gives the roll/pitch moments.
    pub fn mix(&self, effort: [f32; 4], c: &RotorCoefficients) -> MixOutput {
        let ok = effort.iter().all(|v| v.is_finite())
            && c.kt.is_finite()
            && c.kq.is_finite()
            && c.kt > 0.0
            && c.kq > 0.0;
        if !ok {
            return MixOutput::default();
        }
        // K^-1 = SIGNS^T / 4 * diag(1/scale): SIGNS has orthogonal rows of norm 2.
        // scale = (kT, ARM_FACTOR kT l, ARM_FACTOR kT l, kQ): two divisions, not four.
        let inv_t = 0.25 / c.kt;
        let inv_m = inv_t / (ARM_FACTOR * self.arm_length_m);
        let w = [
            effort[0] * inv_t,
            effort[1] * inv_m,
            effort[2] * inv_m,
            effort[3] * (0.25 / c.kq),
        ];
        let o_max = self.omega_max_rad_s * self.omega_max_rad_s;
        let mut rp = [0.0f32; 4];
        let mut yaw = [0.0f32; 4];
        for i in 0..4 {
            rp[i] = SIGNS[1][i] * w[1] + SIGNS[2][i] * w[2];
            yaw[i] = SIGNS[3][i] * w[3];
        }
        let (lo, hi) = rp
            .iter()
            .fold((f32::MAX, f32::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
        let mut saturated = false;
        let mut thrust = w[0];
        if hi - lo > o_max {
            // Even with the thrust re-centred the roll/pitch spread does not fit: scale it.
            let k = o_max / (hi - lo);
            for v in rp.iter_mut() {
                *v *= k;
            }
            thrust = -lo * k;
            saturated = true;
        } else {
            let t = thrust.clamp(-lo, o_max - hi);
            saturated |= t != thrust;
            thrust = t;
        }
        // Yaw: the largest fraction k in [0, 1] that keeps every rotor inside [0, o_max].
        let mut k_yaw = 1.0f32;
        for i in 0..4 {
            let base = thrust + rp[i];
            let y = yaw[i];
            if y > 0.0 && base + y > o_max {
                k_yaw = k_yaw.min(((o_max - base) / y).max(0.0));
            } else if y < 0.0 && base + y < 0.0 {
                k_yaw = k_yaw.min((base / -y).max(0.0));
            }
        }
        saturated |= k_yaw < 1.0;
        let mut omega = [0.0f32; 4];
        for i in 0..4 {
            let sq = (thrust + rp[i] + k_yaw * yaw[i]).clamp(0.0, o_max);
            omega[i] = sqrtf(sq);
        }
        MixOutput {
            omega_rad_s: omega,
            effort: self.effort(omega, c),
            saturated,
            valid: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const AIR: RotorCoefficients = RotorCoefficients {
        kt: 7.180_797e-5,
        kq: 3.465_248e-8,
    };
    const WATER: RotorCoefficients = RotorCoefficients {
        kt: 7.904_443e-6,
        kq: 4.799_922e-6,
    };

    fn mixer() -> Mixer {
        Mixer::new(0.19, 890.118).unwrap()
    }

    fn close(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    #[test]
    fn test_hover_hand_computed() {
        // U1 = m g = 11.772 N in air: Omega = sqrt(11.772 / (4 * 7.1808e-5)) = 202.44 rad/s each
        let out = mixer().mix([11.772, 0.0, 0.0, 0.0], &AIR);
        for w in out.omega_rad_s {
            assert!((w - 202.44).abs() < 0.05, "{out:?}");
        }
        assert!(!out.saturated && out.valid);
    }

    #[test]
    fn test_inverse_of_k_round_trips() {
        let m = mixer();
        for c in [AIR, WATER] {
            let u = [
                15.0 * c.kt / AIR.kt,
                0.2 * c.kt / AIR.kt,
                -0.1 * c.kt / AIR.kt,
                0.01 * c.kq / AIR.kq * 0.1,
            ];
            let out = m.mix(u, &c);
            assert!(!out.saturated, "{out:?}");
            for j in 0..4 {
                assert!(
                    close(out.effort[j], u[j], 1e-3),
                    "{j}: {:?} vs {u:?}",
                    out.effort
                );
            }
        }
    }

    #[test]
    fn test_roll_moment_hand_computed() {
        // U2 = 0.1 N m alone on top of hover: O1 - O2 - O3 + O4 = 0.1 / (0.7071 * 7.18e-5 * 0.19)
        // = 10366.0 -> rotors 1 and 4 get +2591.5 rad^2/s^2 over hover (40982.0)
        let out = mixer().mix([11.772, 0.1, 0.0, 0.0], &AIR);
        let o: [f32; 4] = core::array::from_fn(|i| out.omega_rad_s[i] * out.omega_rad_s[i]);
        assert!(close(o[0] - 40_982.0, 2_591.5, 2e-3), "{o:?}");
        assert!(close(o[1], o[2], 1e-6) && close(o[0], o[3], 1e-6));
        assert!(o[1] < o[0]);
    }

    #[test]
    fn test_saturation_keeps_roll_pitch_first() {
        // A huge thrust with a roll moment: thrust is cut, the roll moment survives whole.
        let m = mixer();
        let out = m.mix([500.0, 1.0, 0.0, 0.0], &AIR);
        assert!(out.saturated);
        assert!(out.effort[0] < 500.0);
        assert!(close(out.effort[1], 1.0, 1e-3), "{out:?}");
        for w in out.omega_rad_s {
            assert!(w <= m.omega_max_rad_s() + 1e-3 && w >= 0.0);
        }
        // Zero thrust asked with a pitch moment: the least thrust that makes the moment.
        let out = m.mix([0.0, 0.0, 0.2, 0.0], &AIR);
        assert!(
            close(out.effort[2], 0.2, 1e-3) && out.effort[0] > 0.0,
            "{out:?}"
        );
        // A moment bigger than the rotors can make is scaled, never exceeds the limits.
        let out = m.mix([10.0, 50.0, 0.0, 0.0], &AIR);
        assert!(out.saturated && out.effort[1] < 50.0 && out.effort[1] > 0.0);
    }

    #[test]
    fn test_yaw_gives_way_first() {
        // Near full thrust a yaw request is cut, the thrust and roll stay.
        let m = mixer();
        let out = m.mix([200.0, 0.3, 0.0, 0.05], &AIR);
        assert!(
            close(out.effort[0], 200.0, 1e-3) && close(out.effort[1], 0.3, 1e-3),
            "{out:?}"
        );
        assert!(out.effort[3] < 0.05 && out.saturated);
    }

    #[test]
    fn test_negative_thrust_stops_the_rotors() {
        let out = mixer().mix([-5.0, 0.0, 0.0, 0.0], &AIR);
        assert_eq!(out.omega_rad_s, [0.0; 4]);
        assert!(out.saturated);
    }

    #[test]
    fn test_flipped_arms_change_the_signs() {
        // arms at pi: a downward body force of -7.85 N needs U1 = +7.85; a +0.1 roll moment needs U2 = -0.1
        let u = effort_from_wrench(-7.85, [0.1, 0.0, -0.02], -1.0).unwrap();
        assert_eq!(u, [7.85, -0.1, -0.0, 0.02]);
        let u = effort_from_wrench(11.0, [0.1, 0.2, 0.3], 1.0).unwrap();
        assert_eq!(u, [11.0, 0.1, 0.2, 0.3]);
        // mid-flip: refused
        assert!(effort_from_wrench(5.0, [0.0; 3], 0.2).is_none());
        assert!(effort_from_wrench(f32::NAN, [0.0; 3], 1.0).is_none());
    }

    #[test]
    fn test_blend_follows_ks() {
        let c = RotorCoefficients::blend(&AIR, &WATER, 0.5);
        assert!(close(c.kt, 0.5 * (AIR.kt + WATER.kt), 1e-6));
        assert_eq!(RotorCoefficients::blend(&AIR, &WATER, 2.0), WATER);
        assert_eq!(RotorCoefficients::blend(&AIR, &WATER, f32::NAN), AIR);
    }

    #[test]
    fn test_non_finite_effort_stops_rotors() {
        let out = mixer().mix([f32::NAN, 0.0, 0.0, 0.0], &AIR);
        assert!(!out.valid && out.omega_rad_s == [0.0; 4]);
        assert!(Mixer::new(0.0, 10.0).is_none());
        assert!(Mixer::new(0.19, f32::INFINITY).is_none());
    }
}
