//! The medium blend: the critical coefficient ks of eq. (20) and the coefficients it blends.

/// ks(h), eq. (20): 0 above the layer (h > eps), 1 below it (h < -eps), linear in between.
/// Continuous in h, so every ks-scaled water term is continuous across the layer.
#[inline]
pub fn ks(h_m: f64, eps_m: f64) -> f64 {
    if h_m > eps_m {
        0.0
    } else if h_m < -eps_m {
        1.0
    } else {
        0.5 * (1.0 - h_m / eps_m)
    }
}

/// w = 4 ks (1 - ks): how much waterplane the vehicle has (deviation from the spec,
/// docs/model.md). 0 in air and fully submerged (ks = 0 or 1: no surface crosses the body), 1 at
/// h = 0, 0.96 afloat (ks = 0.6); continuous in h because ks is.
#[inline]
pub fn waterplane_weight(ks: f64) -> f64 {
    4.0 * ks * (1.0 - ks)
}

/// `term()` where a medium's share (ks or 1 - ks) is non-zero, else zero (`T::default()`)
/// without computing it: every term the share scales is +-0 there (in air, all water terms).
/// Only the sign of such a zero can differ from computing it, and each resultant ends with the
/// disturbance (+0 unless set), whose addition makes any zero +0.
#[inline(always)]
pub fn acting<T: Default>(share: f64, term: impl FnOnce() -> T) -> T {
    if share == 0.0 {
        T::default()
    } else {
        term()
    }
}

/// (1 - ks) air + ks water: the blend of kT and kQ across the layer (spec, "Rotors").
#[inline]
pub fn blend(air: f64, water: f64, ks: f64) -> f64 {
    (1.0 - ks) * air + ks * water
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ks_matches_eq_20_and_its_limits() {
        let eps = 0.25;
        assert_eq!(ks(10.0, eps), 0.0);
        assert_eq!(ks(-10.0, eps), 1.0);
        assert_eq!(ks(0.0, eps), 0.5);
        assert_eq!(ks(eps, eps), 0.0);
        assert_eq!(ks(-eps, eps), 1.0);
        assert!((ks(-0.05, eps) - 0.6).abs() < 1e-15);
        assert!((ks(0.125, eps) - 0.25).abs() < 1e-15);
    }

    #[test]
    fn ks_is_continuous_and_monotone() {
        let eps = 0.25;
        let d = 1e-9;
        for h in [-eps, 0.0, eps] {
            assert!((ks(h + d, eps) - ks(h - d, eps)).abs() <= 2.0 * d / (2.0 * eps) + 1e-15);
        }
        let mut last = 1.0;
        for i in 0..=1000 {
            let h = -1.0 + 2.0 * i as f64 / 1000.0;
            let k = ks(h, eps);
            assert!(k <= last);
            last = k;
        }
    }

    #[test]
    fn waterplane_weight_vanishes_off_the_surface() {
        let eps = 0.25;
        assert_eq!(waterplane_weight(ks(eps, eps)), 0.0);
        assert_eq!(waterplane_weight(ks(-eps, eps)), 0.0);
        assert_eq!(waterplane_weight(ks(3.0, eps)), 0.0);
        assert_eq!(waterplane_weight(ks(-3.0, eps)), 0.0);
        assert_eq!(waterplane_weight(ks(0.0, eps)), 1.0);
        assert!((waterplane_weight(ks(-0.05, eps)) - 0.96).abs() < 1e-14);
        // Continuous at the layer's edges: slope 4 / (2 eps) = 8 /m there.
        let d = 1e-9;
        for h in [-eps, eps] {
            let jump = waterplane_weight(ks(h + d, eps)) - waterplane_weight(ks(h - d, eps));
            assert!(jump.abs() <= 8.0 * d * (1.0 + 1e-6), "{h}: {jump}");
        }
    }

    #[test]
    fn blend_endpoints() {
        assert_eq!(blend(3.0, 7.0, 0.0), 3.0);
        assert_eq!(blend(3.0, 7.0, 1.0), 7.0);
        assert_eq!(blend(3.0, 7.0, 0.5), 5.0);
    }
}
