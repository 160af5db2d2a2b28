//! The loop's side of the live view. The lock-step loop calls [`Publisher::step`] once a step and
//! [`Publisher::frame_out`] for each outgoing frame; both only read the vehicle. The server asks
//! for a snapshot by raising a flag (about 30 times a wall-clock second); the loop answers at its
//! next step with `try_lock`, never waiting: if the server holds the slot, it answers one step
//! later. So the loop's cost is one relaxed atomic load a step, plus a snapshot 30 times a second,
//! whatever `--speedup`, and nothing the loop computes depends on the view.

use super::schema::{FenceCircle, FencePolygon, LinkState, Scene, State, Text, TrackPoint};
use crate::net::PeerTable;
use crate::sim::vehicle::Vehicle;
use firmware_core::feedback::Actuators;
use firmware_core::params::Param;
use mavlink::dialects::common::{MavCmd, MavMessage};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// One path point per this much simulated time (the trail and the strips).
pub const TRACK_EVERY_US: u64 = 50_000;
/// Path points kept between two snapshots at most (the excess is dropped and counted).
const MAX_PENDING_TRACK: usize = 4096;
/// STATUSTEXTs kept between two snapshots at most.
const MAX_PENDING_TEXTS: usize = 64;
/// A peer counts as connected when heard within this much simulated time (heartbeats are 1 Hz).
const HEARD_WITHIN_US: u64 = 5_000_000;
/// MAVLink message id of STATUSTEXT.
const STATUSTEXT_ID: u32 = 253;

/// What the loop hands to the server.
#[derive(Debug, Default)]
pub struct Slot {
    /// The latest state (taken by the server).
    pub state: Option<State>,
    /// Path points since the last take.
    pub track: Vec<TrackPoint>,
    /// STATUSTEXTs since the last take.
    pub texts: Vec<Text>,
    /// The scene, when it changed since the last take.
    pub scene: Option<Scene>,
}

/// Shared between the loop and the server.
#[derive(Debug, Default)]
pub struct Shared {
    /// Raised by the server: the loop puts a snapshot in the slot at its next step.
    pub wanted: AtomicBool,
    /// The hand-over.
    pub slot: Mutex<Slot>,
    /// Snapshots the loop could not hand over because the server held the slot.
    pub busy: AtomicU64,
    /// Path points and texts dropped because the server took none for long.
    pub overflow: AtomicU64,
}

/// Scene inputs that, when changed, mean a new scene.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SceneKey {
    mission: u32,
    fence: u32,
    alt_max: f32,
    depth_max: f32,
}

/// The loop's side: owned by the runner.
#[derive(Debug)]
pub struct Publisher {
    shared: Arc<Shared>,
    next_track_us: u64,
    track: Vec<TrackPoint>,
    texts: Vec<Text>,
    scene_key: Option<SceneKey>,
}

impl Publisher {
    /// A publisher into `shared` (the server holds the other end).
    pub fn new(shared: Arc<Shared>) -> Self {
        Self {
            shared,
            next_track_us: 0,
            track: Vec::new(),
            texts: Vec::new(),
            scene_key: None,
        }
    }

    /// After the step's control and before the plant advances: a path point when due, a
    /// snapshot when the server asked for one.
    pub fn step(&mut self, vehicle: &Vehicle, actuators: &Actuators, peers: &PeerTable) {
        let now_us = vehicle.now_us();
        if now_us >= self.next_track_us {
            self.next_track_us = now_us + TRACK_EVERY_US;
            if self.track.len() < MAX_PENDING_TRACK {
                let p = &vehicle.plant().state().position_enu_m;
                let mode = vehicle.autopilot().flight_controller().medium().number();
                self.track
                    .push(TrackPoint(now_us as f64 * 1e-6, p.x, p.y, p.z, mode));
            } else {
                self.shared.overflow.fetch_add(1, Ordering::Relaxed);
            }
        }
        if !self.shared.wanted.load(Ordering::Relaxed) {
            return;
        }
        let Ok(mut slot) = self.shared.slot.try_lock() else {
            self.shared.busy.fetch_add(1, Ordering::Relaxed);
            return;
        };
        slot.state = Some(state_of(vehicle, actuators, peers));
        slot.track.append(&mut self.track);
        slot.texts.append(&mut self.texts);
        let key = scene_key(vehicle);
        if self.scene_key != Some(key) {
            self.scene_key = Some(key);
            slot.scene = Some(scene_of(vehicle));
        }
        drop(slot);
        self.shared.wanted.store(false, Ordering::Relaxed);
    }

    /// An outgoing frame: a STATUSTEXT is kept for the page (other frames cost a byte check).
    pub fn frame_out(&mut self, frame: &[u8], t_s: f64) {
        let id = match frame {
            [0xFD, _, _, _, _, _, _, a, b, c, ..] => u32::from_le_bytes([*a, *b, *c, 0]),
            [0xFE, _, _, _, _, id, ..] => u32::from(*id),
            _ => return,
        };
        if id != STATUSTEXT_ID {
            return;
        }
        if self.texts.len() >= MAX_PENDING_TEXTS {
            self.shared.overflow.fetch_add(1, Ordering::Relaxed);
            return;
        }
        let Some(Ok(f)) = firmware_core::link::wire::Frames::new(frame).next() else {
            return;
        };
        if let Ok(MavMessage::STATUSTEXT(s)) = f.parse() {
            self.texts.push(Text {
                t_s,
                severity: s.severity as u8,
                text: s.text.to_str().unwrap_or("").to_string(),
            });
        }
    }
}

/// The vehicle now.
fn state_of(v: &Vehicle, act: &Actuators, peers: &PeerTable) -> State {
    let plant = v.plant();
    let s = plant.state();
    let ap = v.autopilot();
    let st = ap.status();
    let fc = ap.flight_controller();
    let q = s.attitude.into_inner();
    let vel = s.velocity_enu_m_s();
    let now_us = v.now_us();
    let heard = peers
        .peers()
        .filter(|(_, p)| {
            p.last_heard_us > 0 && now_us.saturating_sub(p.last_heard_us) < HEARD_WITHIN_US
        })
        .count();
    State {
        t_s: s.t_s,
        pos_m: [s.position_enu_m.x, s.position_enu_m.y, s.position_enu_m.z],
        vel_m_s: [vel.x, vel.y, vel.z],
        q: [q.w, q.i, q.j, q.k],
        euler_rad: s.euler_rad(),
        omega_rad_s: s.rotor_omega_rad_s,
        omega_cmd_rad_s: act.rotor_omega_cmd_rad_s.map(f64::from),
        arm_rad: s.arm_angle_rad,
        arm_cmd_rad: f64::from(act.arm_angle_cmd_rad),
        ks: plant.medium_ks(),
        medium: st.medium.name().to_string(),
        medium_num: st.medium.number(),
        flight_mode: Some(st.mode.to_string()),
        armed: Some(st.armed),
        setpoint_m: st.setpoint.map(|sp| sp.position_enu_m.map(f64::from)),
        target_m: Some(fc.status().target_enu_m.map(f64::from)),
        link: Some(LinkState {
            peers_heard: heard as u32,
            signing: ap.signing_on(),
            lost: st.link_lost,
        }),
    }
}

fn scene_key(v: &Vehicle) -> SceneKey {
    let ap = v.autopilot();
    let m = ap.mission();
    SceneKey {
        mission: m.store().generation(),
        fence: m.fence().generation(),
        alt_max: ap.params().get(Param::FENCE_ALT_MAX),
        depth_max: ap.params().get(Param::FENCE_DEPTH_MAX),
    }
}

/// Mission, fence and limits from the firmware; the layer and the vehicle from the plant.
fn scene_of(v: &Vehicle) -> Scene {
    let ap = v.autopilot();
    let m = ap.mission();
    let waypoints_m = m
        .store()
        .items()
        .iter()
        .filter_map(|i| i.nav.position_enu_m())
        .collect();
    let mut scene = Scene {
        waypoints_m,
        alt_max_m: Some(ap.params().get(Param::FENCE_ALT_MAX)).filter(|x| *x > 0.0),
        depth_max_m: Some(ap.params().get(Param::FENCE_DEPTH_MAX)).filter(|x| *x > 0.0),
        layer_eps_m: v.plant().params().medium.eps_m,
        arm_length_m: v.plant().params().vehicle.arm_length_m,
        surface: super::schema::Surface::of(
            v.plant().wave_components(),
            v.plant().params().medium.gravity_m_s2,
        ),
        ..Scene::default()
    };
    // Polygon vertices come consecutive, param1 the vertex count (the mission protocol's form).
    let mut left = 0usize;
    for item in m.fence().items() {
        let n = &item.nav;
        let Some(c) = n.horizontal_enu_m() else {
            continue;
        };
        match n.command {
            MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
            | MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION => {
                scene.fence_circles.push(FenceCircle {
                    center_m: c,
                    radius_m: n.param1,
                    inclusion: n.command == MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                });
            }
            MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            | MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
                if left == 0 {
                    left = (n.param1.max(1.0)) as usize;
                    scene.fence_polygons.push(FencePolygon {
                        vertices_m: Vec::new(),
                        inclusion: n.command == MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                    });
                }
                if let Some(p) = scene.fence_polygons.last_mut() {
                    p.vertices_m.push(c);
                }
                left -= 1;
            }
            _ => {}
        }
    }
    scene
}
