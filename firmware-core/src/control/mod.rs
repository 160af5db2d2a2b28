//! Control laws as plain libraries (PX4 style): no parameters read, no modes, just math.
//!
//! Each law has `set_gains` (validated), `update` (returns the output), `reset` and a status getter.
//! Non-finite inputs are refused: `update` then returns a zero output and marks itself invalid,
//! so a NaN can never reach the motors. Units are in the names and docs.
//!
//! - [`saturation`]: the continuous saturation of eq. (27).
//! - [`sliding_surface`]: the sliding manifold sigma = k1 e + k2 e_dot of eq. (23).
//! - [`integral`]: the integral of an integral sliding surface s = sigma + k_I int(sigma) (eq. 23
//!   extended, issue 8): the robust laws' state, one per axis and per medium's law.
//! - [`drag_adapt`]: the robust x/y law's adaptive water drag model (current and drag scale).
//! - [`altitude`]: the altitude SMC of eqs. (24)-(26): thrust along the body z axis.
//! - [`position`]: x/y sliding-mode position control -> desired roll and pitch.
//! - [`attitude`]: the attitude SMC of eq. (28): body moments.

pub mod altitude;
pub mod attitude;
pub mod drag_adapt;
pub mod integral;
pub mod position;
pub mod saturation;
pub mod sliding_surface;

/// Why a gain set was refused; the law keeps its previous gains.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainError {
    /// A gain is NaN or infinite.
    NotFinite,
    /// A gain that must be positive is zero or negative.
    NotPositive,
}

/// Check that every value is finite and strictly positive.
pub(crate) fn check_positive(values: &[f32]) -> Result<(), GainError> {
    for v in values {
        if !v.is_finite() {
            return Err(GainError::NotFinite);
        }
        if *v <= 0.0 {
            return Err(GainError::NotPositive);
        }
    }
    Ok(())
}

/// True when every value is finite.
pub(crate) fn all_finite(values: &[f32]) -> bool {
    // 0 x is 0 for finite x and NaN for NaN and +-inf: no branch per value.
    values.iter().fold(0.0f32, |z, v| z + v * 0.0) == 0.0
}
