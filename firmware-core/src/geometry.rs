//! The rotor geometry of eq. (4): U = K [O1^2 O2^2 O3^2 O4^2]^T, K = diag(kT, sqrt(2)/2 kT l,
//! sqrt(2)/2 kT l, kQ) * SIGNS. One table, used by the firmware's mixer and by the plant.

/// Sign pattern of eq. (4); rows are U1 (thrust), U2 (roll), U3 (pitch), U4 (yaw), columns motors 1-4.
pub const SIGNS: [[f32; 4]; 4] = [
    [1.0, 1.0, 1.0, 1.0],
    [1.0, -1.0, -1.0, 1.0],
    [1.0, 1.0, -1.0, -1.0],
    [1.0, -1.0, 1.0, -1.0],
];

/// Spin sense of rotor i for the gyroscopic term: Omega_r = O1 - O2 + O3 - O4 (the yaw row of K).
pub const SPIN: [f32; 4] = SIGNS[3];

/// Moment-arm factor of the roll and pitch rows of eq. (4): sqrt(2)/2 (arms at 45 degrees).
pub const ARM_FACTOR: f32 = core::f32::consts::FRAC_1_SQRT_2;
