//! The plant's attitude as the firmware's f32 Euler angles: the same bits as rounding
//! [`quaternion_to_euler`] (nalgebra's formula on glibc's `asin`, `cos` and `atan2`) to f32, at
//! about half its cost (it runs every control step; docs/performance.md).
//!
//! Ziv's rounding test. The angles are computed straight from the same rotation matrix with the
//! `libm` crate (musl's functions, under 1 ulp), without the reference's `cos` and divisions,
//! which cancel exactly in the mathematics. The fast angle and the reference are both within a
//! few f64 ulps (relative) of the exact angle of that matrix, so where the interval
//! a (1 +- 2^-40), thousands of ulps wide, rounds to one f32, the reference rounds to it too.
//! Otherwise the reference itself is computed: near gimbal lock, for angles below 1e-30, and
//! where an angle is within the interval of halfway between two f32 (rare, but tiny differences
//! of near-equal products, with few significant bits, land there often: a pitch of ~1e-9 rad at
//! yaw 90 deg). Zero numerators give exactly +-0 or +-pi on both sides.

use nalgebra::UnitQuaternion;

use crate::plant::quaternion_to_euler;

/// Half-width of the rounding test's interval, relative: 2^-40, ~8000 f64 ulps.
const REL_TOL: f64 = 1.0 / (1u64 << 40) as f64;

/// Below this the relative error bounds are not claimed (subnormal quotients in the
/// reference): such angles take the reference.
const TINY_RAD: f64 = 1e-30;

/// Beyond this |sin(pitch)| the reference's division by cos(pitch) loses its guarantee near the
/// gimbal lock: the reference is taken.
const MAX_SIN_PITCH: f64 = 0.9;

/// (roll, pitch, yaw) [rad] of `q` in f32: bit for bit `quaternion_to_euler(q)` as f32.
#[inline]
pub fn euler_f32(q: &UnitQuaternion<f64>) -> [f32; 3] {
    match fast(q) {
        Some(e) => e,
        None => reference(q),
    }
}

/// The reference: nalgebra's angles rounded to f32.
fn reference(q: &UnitQuaternion<f64>) -> [f32; 3] {
    let e = quaternion_to_euler(q);
    [e[0] as f32, e[1] as f32, e[2] as f32]
}

/// The fast angles where the rounding test proves them equal to the reference's, else `None`.
#[inline]
fn fast(q: &UnitQuaternion<f64>) -> Option<[f32; 3]> {
    // The matrix the reference starts from (`UnitQuaternion::euler_angles`), bit for bit.
    let m = q.to_rotation_matrix();
    let m = m.matrix();
    let s = m[(2, 0)];
    // NaN (a failed run's state) takes the reference too
    if s.is_nan() || s.abs() >= MAX_SIN_PITCH {
        return None;
    }
    // Reference: pitch = -asin(m20), roll = atan2(m21 / c, m22 / c), yaw = atan2(m10 / c, m00 / c)
    // with c = cos(pitch) > 0; + 0.0 as in quaternion_to_euler.
    let pitch = -libm::asin(s) + 0.0;
    let roll = libm::atan2(m[(2, 1)], m[(2, 2)]) + 0.0;
    let yaw = libm::atan2(m[(1, 0)], m[(0, 0)]) + 0.0;
    Some([
        rounded(roll, m[(2, 1)])?,
        rounded(pitch, s)?,
        rounded(yaw, m[(1, 0)])?,
    ])
}

/// `a` as f32 when every value within a relative 2^-40 of it rounds to that same f32.
/// `numerator`: the sine-side input of the angle; when it is exactly +-0 both sides give
/// exactly +-0 or +-pi, so `a` is taken as it is.
#[inline(always)]
fn rounded(a: f64, numerator: f64) -> Option<f32> {
    if numerator == 0.0 {
        return Some(a as f32);
    }
    let d = a.abs() * REL_TOL;
    let (lo, hi) = ((a - d) as f32, (a + d) as f32);
    (lo == hi && a.abs() > TINY_RAD).then_some(lo)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Quaternion;

    /// splitmix64: reproducible test inputs without a dependency.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [-1, 1).
        fn unit(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    fn bits(e: [f32; 3]) -> [u32; 3] {
        e.map(f32::to_bits)
    }

    /// Quaternions of every kind the plant produces: any attitude, small tilts at any yaw,
    /// near-level with tiny angles, yaw near 0 and near +-pi, exact axes.
    fn attitudes(n: usize) -> Vec<UnitQuaternion<f64>> {
        let mut rng = Rng(7);
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let q = match i % 6 {
                0 => Quaternion::new(rng.unit(), rng.unit(), rng.unit(), rng.unit()),
                1 => {
                    let e = [0.5 * rng.unit(), 0.5 * rng.unit(), 3.2 * rng.unit()];
                    UnitQuaternion::from_euler_angles(e[0], e[1], e[2]).into_inner()
                }
                2 => {
                    let k = 10f64.powf(-12.0 * (0.5 + 0.5 * rng.unit()));
                    let e = [k * rng.unit(), k * rng.unit(), k * rng.unit()];
                    UnitQuaternion::from_euler_angles(e[0], e[1], e[2]).into_inner()
                }
                3 => {
                    let yaw = std::f64::consts::PI + 1e-9 * rng.unit();
                    UnitQuaternion::from_euler_angles(0.1 * rng.unit(), 0.1 * rng.unit(), yaw)
                        .into_inner()
                }
                4 => {
                    // level at yaw 90 deg: sin(pitch) is a difference of near-equal products with
                    // few significant bits (the air long leg's fallbacks)
                    let yaw = std::f64::consts::FRAC_PI_2 + 1e-8 * rng.unit();
                    UnitQuaternion::from_euler_angles(0.2 * rng.unit(), 1e-9 * rng.unit(), yaw)
                        .into_inner()
                }
                _ => [
                    Quaternion::identity(),
                    Quaternion::new(0.0, 1.0, 0.0, 0.0),
                    Quaternion::new(0.0, 0.0, 0.0, 1.0),
                    Quaternion::new(-1.0, 0.0, 0.0, 0.0),
                ][i / 6 % 4],
            };
            if q.norm() > 0.0 {
                out.push(UnitQuaternion::new_normalize(q));
            }
        }
        out
    }

    #[test]
    fn test_every_attitude_gives_the_reference_bits() {
        for q in attitudes(400_000) {
            assert_eq!(bits(euler_f32(&q)), bits(reference(&q)), "{q:?}");
        }
    }

    #[test]
    fn test_fast_path_is_taken_and_right_where_it_is_taken() {
        let qs = attitudes(400_000);
        let mut taken = 0usize;
        for q in &qs {
            if let Some(e) = fast(q) {
                taken += 1;
                assert_eq!(bits(e), bits(reference(q)), "{q:?}");
            }
        }
        // most take it; the few-bit pitches at yaw 90 deg often cannot, and then the reference
        // gives the bits (checked in the test above)
        assert!(taken * 10 > qs.len() * 5, "{taken} of {}", qs.len());
        assert!(
            taken * 100 < qs.len() * 99,
            "{taken} of {}: no fallback tried",
            qs.len()
        );
    }

    #[test]
    fn test_a_non_finite_attitude_takes_the_reference() {
        let q = UnitQuaternion::new_unchecked(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
        assert_eq!(fast(&q), None);
        assert_eq!(bits(euler_f32(&q)), bits(reference(&q)));
    }

    #[test]
    fn test_the_rounding_test_refuses_an_ambiguous_angle() {
        // halfway between two f32 neighbours of 0.1: either could be the reference's
        let a = 0.1f32 as f64;
        let next = f32::from_bits(0.1f32.to_bits() + 1) as f64;
        let mid = 0.5 * (a + next);
        assert_eq!(rounded(mid, 1.0), None);
        assert_eq!(rounded(a, 1.0), Some(0.1f32));
        assert_eq!(rounded(1e-31, 1.0), None, "below TINY_RAD");
        assert_eq!(
            rounded(-0.0, -0.0).map(f32::to_bits),
            Some((-0.0f32).to_bits())
        );
    }
}
