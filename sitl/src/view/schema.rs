//! The stream's messages (JSON text frames, documented in docs/view.md). Every message carries
//! `"v": SCHEMA_VERSION` and a `"type"`: `hello` (first, to each client), `state` (live, about
//! 30 a second), `recording` (after `hello`, the whole decimated recording of `sitl view`).
//! Positions are local ENU [m] from home on the water surface (z up, negative under water); the
//! attitude is the body (x forward, y left, z up) to ENU quaternion.

use serde::Serialize;

/// Version of the message schema; bumped when a field changes meaning or goes away.
pub const SCHEMA_VERSION: u32 = 1;

/// The vehicle at one step.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct State {
    /// Simulated time [s].
    pub t_s: f64,
    /// Position ENU [m].
    pub pos_m: [f64; 3],
    /// Velocity ENU [m/s].
    pub vel_m_s: [f64; 3],
    /// Attitude, body FLU to ENU: w, x, y, z.
    pub q: [f64; 4],
    /// Roll, pitch, yaw [rad] (ZYX, the paper's convention).
    pub euler_rad: [f64; 3],
    /// Rotor speeds [rad/s].
    pub omega_rad_s: [f64; 4],
    /// Commanded rotor speeds [rad/s].
    pub omega_cmd_rad_s: [f64; 4],
    /// Arm angle [rad]: 0 air configuration, pi water configuration.
    pub arm_rad: f64,
    /// Commanded arm angle [rad].
    pub arm_cmd_rad: f64,
    /// The medium coefficient ks of eq. (20): 0 air, 1 water.
    pub ks: f64,
    /// Medium mode (Figure 5) name, e.g. `AIR`, `WATER`.
    pub medium: String,
    /// Medium mode number (0..=7, the order of Figure 5).
    pub medium_num: u8,
    /// Flight mode (HOLD, MISSION, ...), if the run has a navigator (`sitl run`).
    pub flight_mode: Option<String>,
    /// Armed, if known.
    pub armed: Option<bool>,
    /// The setpoint handed to the flight controller, ENU [m].
    pub setpoint_m: Option<[f64; 3]>,
    /// The controller's position target after its medium shaping, ENU [m].
    pub target_m: Option<[f64; 3]>,
    /// The MAVLink link (live runs only).
    pub link: Option<LinkState>,
}

/// The MAVLink link as the vehicle sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LinkState {
    /// Peers (ground stations, SDK clients) heard from in the last few simulated seconds.
    pub peers_heard: u32,
    /// MAVLink 2 signing on.
    pub signing: bool,
    /// The firmware counts its ground stations lost (the link failsafe's condition).
    pub lost: bool,
}

/// One point of the path, for the trail and the strips: time [s], ENU [m], medium mode number.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrackPoint(pub f64, pub f64, pub f64, pub f64, pub u8);

/// A STATUSTEXT the vehicle sent.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Text {
    /// Simulated time it was sent [s].
    pub t_s: f64,
    /// MAV_SEVERITY (0 emergency .. 7 debug).
    pub severity: u8,
    /// The text.
    pub text: String,
}

/// What changes rarely: mission, fence, limits, the water and the layer.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Scene {
    /// Mission waypoints with a position, ENU [m], in mission order.
    pub waypoints_m: Vec<[f32; 3]>,
    /// Geofence circles.
    pub fence_circles: Vec<FenceCircle>,
    /// Geofence polygons.
    pub fence_polygons: Vec<FencePolygon>,
    /// FENCE_ALT_MAX [m] above the surface, when set.
    pub alt_max_m: Option<f32>,
    /// FENCE_DEPTH_MAX [m] below the surface (positive), when set.
    pub depth_max_m: Option<f32>,
    /// Half thickness eps of the transition layer [m]: the band is -eps <= z <= eps.
    pub layer_eps_m: f64,
    /// The water surface the plant uses.
    pub surface: Surface,
    /// Arm length [m] (centre to rotor), to draw the vehicle to scale.
    pub arm_length_m: f64,
}

/// The water surface.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Surface {
    /// `flat`: the plane z = `z_m`; `waves`: z = `z_m` + eta(x, y, t), the plant's sea.
    pub kind: &'static str,
    /// Mean height, ENU [m].
    pub z_m: f64,
    /// The sea's components (`waves`), each `[amplitude_m, omega_rad_s, direction_rad, phase_rad]`:
    /// eta = sum A cos(k cos(beta) x + k sin(beta) y - omega t + phi), k = omega^2 / g (deep-water
    /// Airy, shared/spec/waves.md); empty when flat.
    pub components: Vec<[f64; 4]>,
    /// g [m/s^2] of k = omega^2 / g.
    pub gravity_m_s2: f64,
}

impl Default for Surface {
    fn default() -> Self {
        Self {
            kind: "flat",
            z_m: 0.0,
            components: Vec::new(),
            gravity_m_s2: 9.80665,
        }
    }
}

impl Surface {
    /// The surface of a plant with these wave components (flat when there are none).
    pub fn of(components: &[crate::plant::surface::WaveComponent], gravity_m_s2: f64) -> Self {
        Self {
            kind: if components.is_empty() {
                "flat"
            } else {
                "waves"
            },
            z_m: 0.0,
            components: components
                .iter()
                .map(|c| [c.amplitude_m, c.omega_rad_s, c.direction_rad, c.phase_rad])
                .collect(),
            gravity_m_s2,
        }
    }
}

/// A geofence circle.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FenceCircle {
    /// Centre, east and north [m].
    pub center_m: [f32; 2],
    /// Radius [m].
    pub radius_m: f32,
    /// Inclusion (stay inside) or exclusion (stay outside).
    pub inclusion: bool,
}

/// A geofence polygon.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FencePolygon {
    /// Vertices, east and north [m].
    pub vertices_m: Vec<[f32; 2]>,
    /// Inclusion or exclusion.
    pub inclusion: bool,
}

/// The first message to every client.
#[derive(Clone, Debug, Serialize)]
pub struct Hello<'a> {
    /// `hello`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// [`SCHEMA_VERSION`].
    pub v: u32,
    /// `live` (a running vehicle) or `recording` (`sitl view FILE`).
    pub source: &'static str,
    /// What is shown (the run, the file).
    pub name: &'a str,
    /// The scene.
    pub scene: &'a Scene,
    /// The path so far (live), oldest first.
    pub track: Vec<TrackPoint>,
    /// The STATUSTEXTs so far (live, the last ones).
    pub texts: Vec<Text>,
    /// The latest state, if any.
    pub state: Option<&'a State>,
}

/// A live update.
#[derive(Clone, Debug, Serialize)]
pub struct Update<'a> {
    /// `state`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// [`SCHEMA_VERSION`].
    pub v: u32,
    /// The vehicle now.
    pub state: &'a State,
    /// Path points since the last update.
    pub track: &'a [TrackPoint],
    /// STATUSTEXTs since the last update.
    pub texts: &'a [Text],
    /// The scene, when it changed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene: Option<&'a Scene>,
    /// Snapshots the loop could not hand over (the server was busy) so far.
    pub skipped: u64,
}

/// A whole recording.
#[derive(Clone, Debug, Serialize)]
pub struct Recording<'a> {
    /// `recording`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// [`SCHEMA_VERSION`].
    pub v: u32,
    /// States in time order.
    pub frames: &'a [State],
    /// The vehicle's STATUSTEXTs in time order (a tlog's; empty for a state CSV).
    pub texts: &'a [Text],
    /// Rows in the file (frames are a decimation of them when there are many).
    pub rows: usize,
}
