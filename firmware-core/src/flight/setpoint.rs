//! What the flight controller tracks: a position target with yaw and optional feed-forward velocity.

/// What the mission layer asks for: a position target in ENU with optional feed-forward velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Target position, inertial ENU [m]; z < 0 is underwater (triggers the crossing on its own).
    pub position_enu_m: [f32; 3],
    /// Feed-forward velocity, inertial ENU [m/s] (0 for a fixed target).
    pub velocity_enu_m_s: [f32; 3],
    /// Target yaw, paper convention (from east, counter-clockwise) [rad].
    pub yaw_rad: f32,
}

impl Setpoint {
    /// Hold `position_enu_m` with yaw 0 and no feed-forward.
    pub const fn hold(position_enu_m: [f32; 3]) -> Self {
        Self {
            position_enu_m,
            velocity_enu_m_s: [0.0; 3],
            yaw_rad: 0.0,
        }
    }

    /// Every component is finite.
    pub(super) fn is_finite(&self) -> bool {
        self.position_enu_m
            .iter()
            .chain(self.velocity_enu_m_s.iter())
            .all(|v| v.is_finite())
            && self.yaw_rad.is_finite()
    }
}
