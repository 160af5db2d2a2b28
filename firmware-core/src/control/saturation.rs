//! The continuous saturation function of eq. (27): the boundary-layer replacement for sign(x) in
//! the switching term of a sliding-mode law, which removes chattering around sigma = 0.

/// sat(x) of eq. (27) with boundary-layer thickness `delta` > 0:
/// -1 for x <= -delta, x / delta inside, +1 for x >= delta.
///
/// A non-finite `x` gives 0 (no switching action). A `delta` that is not finite and positive
/// degrades to sign(x) (the delta -> 0 limit), with sign(0) = 0.
pub fn sat(x: f32, delta: f32) -> f32 {
    if !x.is_finite() {
        return 0.0;
    }
    // finite and positive, as two comparisons (NaN fails both)
    if !(delta > 0.0 && delta < f32::INFINITY) {
        return if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        };
    }
    // eq. (27)
    if x >= delta {
        1.0
    } else if x <= -delta {
        -1.0
    } else {
        x / delta
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_outside_boundary_layer_is_plus_minus_one() {
        // GIVEN delta = 0.5 WHEN |x| >= delta THEN sat is +-1 (eq. 27 rows 1 and 3)
        assert_eq!(sat(0.5, 0.5), 1.0);
        assert_eq!(sat(3.0, 0.5), 1.0);
        assert_eq!(sat(-0.5, 0.5), -1.0);
        assert_eq!(sat(-7.0, 0.5), -1.0);
    }

    #[test]
    fn test_inside_boundary_layer_is_linear() {
        // sat(0.2; 0.5) = 0.2 / 0.5 = 0.4 (eq. 27 row 2)
        assert!((sat(0.2, 0.5) - 0.4).abs() < 1e-7);
        assert!((sat(-0.1, 0.5) + 0.2).abs() < 1e-7);
        assert_eq!(sat(0.0, 0.5), 0.0);
    }

    #[test]
    fn test_continuous_at_the_edges() {
        let d = 0.3;
        let below = sat(d - 1e-6, d);
        assert!((below - 1.0).abs() < 1e-4);
        assert!((sat(-d + 1e-6, d) + 1.0).abs() < 1e-4);
    }

    #[test]
    fn test_non_finite_inputs() {
        assert_eq!(sat(f32::NAN, 0.5), 0.0);
        assert_eq!(sat(f32::INFINITY, 0.5), 0.0);
        // invalid delta degrades to sign()
        assert_eq!(sat(0.01, 0.0), 1.0);
        assert_eq!(sat(-0.01, f32::NAN), -1.0);
        assert_eq!(sat(0.0, -1.0), 0.0);
    }
}
