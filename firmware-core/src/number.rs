//! Strict numbers: the rule every float that comes over the link is read by. NaN means "not
//! set" only where MAVLink says so (command parameters, a waypoint's yaw); +-Inf is never a
//! value and never "not set": it is refused. Finite values go on to the reader's own range
//! check, which also refuses the huge (1e38) and the denormal where they cannot be carried out.
//! Pure functions, so handlers and fuzz targets call the same code.

use core::fmt;

/// One full turn [rad]: the largest heading magnitude accepted. Headings come as [0, 2 pi) or
/// (-pi, pi]; beyond a turn a number is no heading anyone means (and at 1e38 an f32 has no
/// digits left for the angle).
pub const MAX_HEADING_RAD: f32 = core::f32::consts::TAU;

/// The special values every float field is tested with (issue 11): NaN, +Inf, -Inf, 1e38, -1e38,
/// 0, -0, a denormal. Tests (and fuzz seeds) use this one list, in this order.
pub const SPECIAL_VALUES: [f32; 8] = [
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    1e38,
    -1e38,
    0.0,
    -0.0,
    1e-40,
];

/// A float that is +-Inf where a value or NaN ("not set") was expected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotFinite(pub f32);

/// A parameter where NaN means "not set": `Ok(None)` for NaN, `Ok(Some(v))` when finite,
/// `Err` for +-Inf.
pub fn nan_unset(v: f32) -> Result<Option<f32>, NotFinite> {
    if v.is_nan() {
        Ok(None)
    } else if v.is_finite() {
        Ok(Some(v))
    } else {
        Err(NotFinite(v))
    }
}

/// `v` as a whole number in `[lo, hi]`, or None (NaN, infinite, fractional, denormal, out of
/// range). -0 is 0.
pub fn whole_in(v: f32, lo: f32, hi: f32) -> Option<u32> {
    (v.is_finite() && libm::truncf(v) == v && v >= lo && v <= hi && v >= 0.0).then_some(v as u32)
}

/// A heading [rad] within one turn either way (finite, |v| <= [`MAX_HEADING_RAD`]).
pub fn heading_ok(v: f32) -> bool {
    libm::fabsf(v) <= MAX_HEADING_RAD
}

/// `v` in `[lo, hi]` (false for NaN).
pub fn within(v: f32, lo: f32, hi: f32) -> bool {
    v >= lo && v <= hi
}

/// A number written short enough for a 50-byte STATUSTEXT: plain between 1e-3 and 1e6 (and 0),
/// exponent form otherwise (`1e38`, `1e-40`), `inf`, `-inf`, `NaN`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f32);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = libm::fabsf(v);
        if !v.is_finite() || a == 0.0 || (1e-3..1e6).contains(&a) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::text;

    const SPECIAL: [f32; 8] = SPECIAL_VALUES;

    #[test]
    fn test_nan_is_unset_inf_is_refused_finite_passes() {
        let got: [Result<Option<f32>, NotFinite>; 8] = SPECIAL.map(nan_unset);
        assert_eq!(got[0], Ok(None));
        assert_eq!(got[1], Err(NotFinite(f32::INFINITY)));
        assert_eq!(got[2], Err(NotFinite(f32::NEG_INFINITY)));
        for (v, g) in SPECIAL.iter().zip(got.iter()).skip(3) {
            assert_eq!(g.map(|o| o.map(f32::to_bits)), Ok(Some(v.to_bits())));
        }
    }

    #[test]
    fn test_whole_in_refuses_everything_but_whole_numbers_in_range() {
        let got = SPECIAL.map(|v| whole_in(v, 0.0, 255.0));
        assert_eq!(got, [None, None, None, None, None, Some(0), Some(0), None]);
        assert_eq!(whole_in(3.0, 0.0, 255.0), Some(3));
        assert_eq!(whole_in(3.5, 0.0, 255.0), None);
        assert_eq!(whole_in(256.0, 0.0, 255.0), None);
    }

    #[test]
    fn test_heading_within_one_turn() {
        let got = SPECIAL.map(heading_ok);
        assert_eq!(got, [false, false, false, false, false, true, true, true]);
        assert!(heading_ok(-6.2) && heading_ok(-MAX_HEADING_RAD) && !heading_ok(6.3));
    }

    #[test]
    fn test_num_fits_a_statustext() {
        let shown = SPECIAL.map(|v| text!("{}", Num(v)));
        let strs: [&str; 8] = core::array::from_fn(|i| shown[i].as_str());
        assert_eq!(
            strs,
            ["NaN", "inf", "-inf", "1e38", "-1e38", "0", "-0", "1e-40"]
        );
        assert_eq!(text!("{}", Num(2.5)).as_str(), "2.5");
        assert_eq!(text!("{}", Num(1e9)).as_str(), "1e9");
        assert_eq!(text!("{}", Num(f32::MAX)).as_str(), "3.4028235e38");
    }
}
