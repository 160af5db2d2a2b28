//! The surface-crossing rule (Section 5.3: vertical inside the layer), one home for its two users:
//! the flight controller's per-step setpoint shaping (`flight::shape`) and the navigator's moving
//! target (`autopilot::navigator`).
//!
//! A target on the other side of the surface is approached on the vehicle's own side, just outside
//! the transition layer at eps + `MOD_MARGIN` from the surface; the vertical crossing starts only
//! within `MOD_XY_RAD` of the target horizontally (an approach in progress is kept up to
//! [`APPROACH_KEEP_FACTOR`] times that), once stopped over the crossing point (speed <=
//! `MOD_VXY_OK`, within `MOD_XY_OK`). Inside the layer x and y are held where the layer was entered
//! (or at the crossing point), so the motion there is vertical; the crossing aims eps +
//! `MOD_MARGIN` past the layer on the target's side. The navigator hands its goal to the
//! controller within [`HANDOVER_SHARE`] of the radius. See `docs/modes.md`, "Layer behaviour".

use crate::params::{Param, ParamStore};

/// An approach in progress is dropped only when the target is this many crossing radii away
/// (hysteresis: a target moving about the radius does not start and stop the approach).
pub const APPROACH_KEEP_FACTOR: f32 = 2.0;

/// Share of the crossing radius within which the navigator hands a goal across the surface to the
/// controller ([`Crossing::hands_over`]). The navigator flies a moving target (cruise speed,
/// feed-forward, braking onto the point over the goal); the handover replaces it by the fixed goal
/// without feed-forward. At half the radius the controller's approach, which starts only within
/// `MOD_XY_RAD`, starts at once with room to spare, and the vehicle is already in the target's
/// braking ramp: the setpoint steps by about half the radius (in air at the defaults 0.5 m at
/// 0.7 m/s, against 1 m at the full 1 m/s cruise speed when handed over at the radius).
pub const HANDOVER_SHARE: f32 = 0.5;

/// How the vehicle crosses the surface (the `MED_EPS` and `MOD_*` crossing parameters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Transition layer half-thickness eps [m] (`MED_EPS`, the mode machine's eps too).
    pub eps_m: f32,
    /// How far past the layer a crossing approaches and aims [m] (`MOD_MARGIN`).
    pub layer_margin_m: f32,
    /// Horizontal distance to the target within which a crossing starts [m] (`MOD_XY_RAD`).
    pub cross_radius_m: f32,
    /// Horizontal speed below which the vertical crossing starts [m/s] (`MOD_VXY_OK`).
    pub cross_speed_ok_m_s: f32,
    /// Distance from the crossing point within which the vertical crossing starts [m]
    /// (`MOD_XY_OK`).
    pub cross_offset_ok_m: f32,
}

impl Crossing {
    /// Read the crossing parameters.
    pub fn from_params(p: &ParamStore) -> Self {
        Self {
            eps_m: p.get(Param::MED_EPS),
            layer_margin_m: p.get(Param::MOD_MARGIN),
            cross_radius_m: p.get(Param::MOD_XY_RAD),
            cross_speed_ok_m_s: p.get(Param::MOD_VXY_OK),
            cross_offset_ok_m: p.get(Param::MOD_XY_OK),
        }
    }

    /// eps + `MOD_MARGIN`: the distance from the surface at which a crossing is approached (own
    /// side) and what it aims for (the other side) [m].
    #[inline]
    pub fn edge_m(&self) -> f32 {
        self.eps_m + self.layer_margin_m
    }

    /// Whether altitude `h_m` is inside the transition layer |h| <= eps.
    #[inline]
    pub fn in_layer(&self, h_m: f32) -> bool {
        h_m.abs() <= self.eps_m
    }

    /// The altitude just outside the layer on one side [m]: +[`Self::edge_m`] above the water,
    /// -[`Self::edge_m`] below it.
    #[inline]
    pub fn outside_layer_m(&self, water_side: bool) -> f32 {
        let edge = self.edge_m();
        if water_side {
            -edge
        } else {
            edge
        }
    }

    /// `z_m` moved out to at least [`Self::edge_m`] from the surface on one side [m]. The
    /// navigator's moving target toward a goal across the surface aims here; the controller reads
    /// a target as leading into the layer only strictly inside the edge
    /// ([`Self::leads_into_layer`]), so it does not take that target for an approach.
    #[inline]
    pub fn keep_outside(&self, z_m: f32, water_side: bool) -> f32 {
        let edge = self.edge_m();
        if water_side {
            z_m.min(-edge)
        } else {
            z_m.max(edge)
        }
    }

    /// Whether a target at altitude `target_z_m` leads into or across the layer for a vehicle at
    /// `h_m` outside it on its side (`water_side`): the target is nearer the surface than the
    /// edge, or beyond it.
    #[inline]
    pub fn leads_into_layer(&self, h_m: f32, target_z_m: f32, water_side: bool) -> bool {
        let edge = self.edge_m();
        if water_side {
            h_m < -self.eps_m && target_z_m > -edge
        } else {
            h_m > self.eps_m && target_z_m < edge
        }
    }

    /// Whether a target `dist_xy_m` away horizontally is near enough to cross to: within
    /// `MOD_XY_RAD`, or within [`APPROACH_KEEP_FACTOR`] times it once the approach has started.
    #[inline]
    pub fn within_radius(&self, dist_xy_m: f32, approach_started: bool) -> bool {
        let r = if approach_started {
            APPROACH_KEEP_FACTOR * self.cross_radius_m
        } else {
            self.cross_radius_m
        };
        dist_xy_m <= r
    }

    /// Whether the vehicle, `offset_m` from the crossing point horizontally and moving at
    /// `speed_xy_m_s`, is stopped over it: the vertical crossing may start.
    #[inline]
    pub fn stopped_over(&self, offset_m: f32, speed_xy_m_s: f32) -> bool {
        speed_xy_m_s <= self.cross_speed_ok_m_s && offset_m <= self.cross_offset_ok_m
    }

    /// Whether a planner hands a goal across the surface to the controller now: the vehicle at
    /// altitude `h_m` is in the layer, or within [`HANDOVER_SHARE`] of the crossing radius of the
    /// goal (`dist_xy_m` horizontally).
    #[inline]
    pub fn hands_over(&self, h_m: f32, dist_xy_m: f32) -> bool {
        self.in_layer(h_m) || dist_xy_m <= HANDOVER_SHARE * self.cross_radius_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule() -> Crossing {
        Crossing {
            eps_m: 0.25,
            layer_margin_m: 0.1,
            cross_radius_m: 1.0,
            cross_speed_ok_m_s: 0.05,
            cross_offset_ok_m: 0.05,
        }
    }

    #[test]
    fn test_defaults_come_from_the_table() {
        let c = Crossing::from_params(&ParamStore::new());
        assert_eq!(c.eps_m, Param::MED_EPS.default_value());
        assert_eq!(c.layer_margin_m, Param::MOD_MARGIN.default_value());
        assert_eq!(c.cross_radius_m, Param::MOD_XY_RAD.default_value());
        assert_eq!(c.cross_speed_ok_m_s, Param::MOD_VXY_OK.default_value());
        assert_eq!(c.cross_offset_ok_m, Param::MOD_XY_OK.default_value());
    }

    #[test]
    fn test_approach_altitude_is_eps_plus_margin_on_each_side() {
        let c = rule();
        assert!((c.edge_m() - 0.35).abs() < 1e-6);
        assert_eq!(c.outside_layer_m(false), c.edge_m());
        assert_eq!(c.outside_layer_m(true), -c.edge_m());
        // higher (deeper) stays, nearer the surface or across is moved out to the edge
        assert_eq!(c.keep_outside(3.0, false), 3.0);
        assert_eq!(c.keep_outside(-2.0, false), c.edge_m());
        assert_eq!(c.keep_outside(-3.0, true), -3.0);
        assert_eq!(c.keep_outside(0.1, true), -c.edge_m());
    }

    #[test]
    fn test_target_at_the_edge_does_not_lead_into_the_layer() {
        let c = rule();
        let edge = c.edge_m();
        // in air: a target below the edge leads in, one at it (the navigator's) does not
        assert!(c.leads_into_layer(3.0, -2.0, false));
        assert!(c.leads_into_layer(3.0, edge - 1e-3, false));
        assert!(!c.leads_into_layer(3.0, c.keep_outside(-2.0, false), false));
        assert!(!c.leads_into_layer(3.0, 2.0, false));
        // under water, mirrored
        assert!(c.leads_into_layer(-3.0, 1.0, true));
        assert!(!c.leads_into_layer(-3.0, c.keep_outside(1.0, true), true));
        // the vehicle itself inside the layer: not an approach (the layer hold applies)
        assert!(!c.leads_into_layer(0.2, -2.0, false));
        assert!(!c.leads_into_layer(-0.2, 1.0, true));
        assert!(c.in_layer(0.25) && c.in_layer(-0.25) && !c.in_layer(0.26));
    }

    #[test]
    fn test_radius_with_hysteresis_and_stop_over_the_point() {
        let c = rule();
        assert!(c.within_radius(1.0, false) && !c.within_radius(1.01, false));
        assert!(c.within_radius(1.9, true) && !c.within_radius(2.01, true));
        assert!(c.stopped_over(0.05, 0.05));
        assert!(!c.stopped_over(0.06, 0.0) && !c.stopped_over(0.0, 0.06));
    }

    #[test]
    fn test_handover_at_half_the_radius_or_in_the_layer() {
        let c = rule();
        assert!(c.hands_over(3.0, 0.5) && !c.hands_over(3.0, 0.51));
        assert!(!c.hands_over(3.0, 1.0), "not at the full radius");
        assert!(c.hands_over(0.1, 8.0) && c.hands_over(-0.25, 8.0));
        // where it hands over, the controller's approach starts at once
        assert!(c.within_radius(HANDOVER_SHARE * c.cross_radius_m, false));
    }
}
