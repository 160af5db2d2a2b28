//! What the vehicle's sensors report besides the true state of [`crate::feedback::Feedback`]:
//! the accelerometer's specific force and whether the GNSS receiver has a fix. The controller
//! does not use them (it flies on the true state, estimator-free); the telemetry shows them
//! (HIGHRES_IMU, SCALED_IMU, RAW_IMU, GPS_RAW_INT) and the position-loss failsafe watches the
//! fix. The host hands them in each step, one way, with the feedback
//! ([`crate::autopilot::Autopilot::sense`]).

use crate::link::telemetry::GRAVITY_M_S2;

/// One step's sensor readings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensors {
    /// Specific force (acceleration minus gravity, what an accelerometer measures), body FLU
    /// [m/s^2]: (0, 0, +g) at rest.
    pub specific_force_body_m_s2: [f32; 3],
    /// The GNSS receiver has a 3D fix (false: failed, e.g. injected with
    /// MAV_CMD_INJECT_FAILURE).
    pub gps_fix: bool,
}

impl Sensors {
    /// At rest and level with a fix: what the telemetry shows before the host says otherwise.
    pub const fn at_rest() -> Self {
        Self {
            specific_force_body_m_s2: [0.0, 0.0, GRAVITY_M_S2],
            gps_fix: true,
        }
    }
}

impl Default for Sensors {
    fn default() -> Self {
        Self::at_rest()
    }
}
