//! What the fly loop records at each logged instant: the numbers the summary and the plots read.

use firmware_core::flight::MediumMode;

/// One logged instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulated time [s].
    pub t_s: f64,
    /// Medium mode after this step's controller update.
    pub mode: MediumMode,
    /// Position [m], ENU.
    pub position_enu_m: [f64; 3],
    /// Velocity [m/s], ENU.
    pub velocity_enu_m_s: [f64; 3],
    /// Roll, pitch, yaw [rad].
    pub euler_rad: [f64; 3],
    /// Body rates [rad/s].
    pub rates_body_rad_s: [f64; 3],
    /// Scenario setpoint [m].
    pub setpoint_enu_m: [f64; 3],
    /// Ideal (base) trajectory point [m].
    pub ideal_enu_m: [f64; 3],
    /// Target after the firmware's shaping for the mode [m].
    pub target_enu_m: [f64; 3],
    /// Desired roll, pitch, yaw [rad].
    pub attitude_sp_rad: [f64; 3],
    /// U1..U4 of the rotor commands [N, N m].
    pub effort: [f64; 4],
    /// Rotor speeds [rad/s] (plant state).
    pub rotor_omega_rad_s: [f64; 4],
    /// Arm angle [rad] (plant state).
    pub arm_angle_rad: f64,
    /// Arm angle command [rad].
    pub arm_cmd_rad: f64,
    /// ks of eq. (20).
    pub ks: f64,
}
