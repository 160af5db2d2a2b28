//! What crosses the firmware boundary each control step: the true vehicle state in (estimator-free)
//! and the actuator commands out. Frames are the paper's: inertial ENU (z up, z = 0 is the water
//! surface), body x forward, y left, z up along the rotor axes in the air configuration.

/// True vehicle state handed to the firmware every step (no estimator: the host reads the plant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feedback {
    /// Position of the centre of gravity, inertial ENU [m]. `position_enu_m[2]` is the altitude h
    /// relative to the water surface (negative = depth).
    pub position_enu_m: [f32; 3],
    /// Velocity of the centre of gravity, inertial ENU [m/s].
    pub velocity_enu_m_s: [f32; 3],
    /// Attitude as a unit quaternion (w, x, y, z), rotating body vectors into ENU.
    pub attitude_q: [f32; 4],
    /// Euler angles in the paper's ZYX convention: roll phi, pitch theta, yaw psi [rad].
    pub euler_rad: [f32; 3],
    /// Body angular rate (p, q, r) [rad/s].
    pub rates_body_rad_s: [f32; 3],
    /// Measured rotor speeds, motor order of eq. (4) [rad/s].
    pub rotor_omega_rad_s: [f32; 4],
    /// Measured arm angle: 0 = air configuration, pi = water configuration [rad].
    pub arm_angle_rad: f32,
    /// Height of the local water surface under the CG above the mean level [m]: the altitude
    /// less the measured clearance (a pressure sensor under water, a downward range finder
    /// above it). 0 on flat water. The firmware knows nothing else of the waves.
    pub surface_height_m: f32,
}

impl Feedback {
    /// At rest, level, at the origin, in the air configuration.
    pub const fn at_rest() -> Self {
        Self {
            position_enu_m: [0.0; 3],
            velocity_enu_m_s: [0.0; 3],
            attitude_q: [1.0, 0.0, 0.0, 0.0],
            euler_rad: [0.0; 3],
            rates_body_rad_s: [0.0; 3],
            rotor_omega_rad_s: [0.0; 4],
            arm_angle_rad: 0.0,
            surface_height_m: 0.0,
        }
    }

    /// Clearance of the CG above the local surface [m] (negative = depth below it): what the
    /// medium decisions use. The altitude itself on flat water.
    pub fn clearance_m(&self) -> f32 {
        self.position_enu_m[2] - self.surface_height_m
    }

    /// Altitude of the centre of gravity above the water surface [m] (negative = depth).
    pub fn altitude_m(&self) -> f32 {
        self.position_enu_m[2]
    }
}

/// Actuator commands out of the firmware every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuators {
    /// Rotor speed commands, motor order of eq. (4), each in [0, Omega_max] [rad/s].
    pub rotor_omega_cmd_rad_s: [f32; 4],
    /// Commanded arm angle: 0 = air configuration, pi = water configuration [rad].
    pub arm_angle_cmd_rad: f32,
}

impl Actuators {
    /// Rotors stopped, arms in the given configuration.
    pub const fn idle(arm_angle_cmd_rad: f32) -> Self {
        Self {
            rotor_omega_cmd_rad_s: [0.0; 4],
            arm_angle_cmd_rad,
        }
    }
}
