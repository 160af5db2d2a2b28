//! The sliding manifold of eq. (23): sigma = k1 e + k2 e_dot. On sigma = 0 the error decays as
//! e_dot = -(k1 / k2) e, so k1 / k2 [1/s] is the surface slope.

use super::{check_positive, GainError};

/// A linear sliding surface with two positive coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlidingSurface {
    k1: f32,
    k2: f32,
    /// k1 / k2, kept so the per-step laws do not divide.
    slope: f32,
}

impl Default for SlidingSurface {
    fn default() -> Self {
        Self {
            k1: 1.0,
            k2: 1.0,
            slope: 1.0,
        }
    }
}

impl SlidingSurface {
    /// A surface with coefficients `k1` [1/s] and `k2` [-]; `None` unless both are finite and > 0.
    pub fn new(k1: f32, k2: f32) -> Option<Self> {
        let mut s = Self::default();
        s.set_gains(k1, k2).ok()?;
        Some(s)
    }

    /// Set k1 and k2 (both finite and > 0); on error the old ones stay.
    pub fn set_gains(&mut self, k1: f32, k2: f32) -> Result<(), GainError> {
        check_positive(&[k1, k2])?;
        self.k1 = k1;
        self.k2 = k2;
        self.slope = k1 / k2;
        Ok(())
    }

    /// k1.
    pub fn k1(&self) -> f32 {
        self.k1
    }

    /// k2.
    pub fn k2(&self) -> f32 {
        self.k2
    }

    /// Surface slope k1 / k2 [1/s].
    pub fn slope(&self) -> f32 {
        self.slope
    }

    /// sigma = k1 e + k2 e_dot, eq. (23). Non-finite inputs give NaN; callers check.
    pub fn sigma(&self, e: f32, e_dot: f32) -> f32 {
        self.k1 * e + self.k2 * e_dot // eq. (23)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_sigma_hand_computed() {
        // k1 = 2, k2 = 0.5, e = 0.3, e_dot = -1 -> sigma = 0.6 - 0.5 = 0.1
        let s = SlidingSurface::new(2.0, 0.5).unwrap();
        assert!((s.sigma(0.3, -1.0) - 0.1).abs() < 1e-6);
        assert!((s.slope() - 4.0).abs() < 1e-6);
    }

    #[test]
    fn test_on_the_surface_error_decays_at_the_slope() {
        // GIVEN e_dot = -(k1/k2) e THEN sigma = 0
        let s = SlidingSurface::new(3.0, 1.5).unwrap();
        let e = 0.8;
        assert!(s.sigma(e, -s.slope() * e).abs() < 1e-6);
    }

    #[test]
    fn test_bad_gains_refused_and_kept() {
        let mut s = SlidingSurface::new(2.0, 1.0).unwrap();
        assert_eq!(s.set_gains(f32::NAN, 1.0), Err(GainError::NotFinite));
        assert_eq!(s.set_gains(1.0, 0.0), Err(GainError::NotPositive));
        assert_eq!(s.set_gains(-1.0, 1.0), Err(GainError::NotPositive));
        assert_eq!((s.k1(), s.k2()), (2.0, 1.0));
        assert!(SlidingSurface::new(0.0, 1.0).is_none());
    }
}
