//! A mission flown in-process by the real firmware: `firmware_core::autopilot::Autopilot`
//! against the plant in lock-step, with a ground station that talks to it in real MAVLink frames
//! (no UDP): it uploads the plan's geofence and rally points (each only if the plan has that
//! section, as `fly_mission.py --plan` does) and the mission through the mission protocol, arms,
//! starts the mission, sends
//! HEARTBEATs at 1 Hz, lands the vehicle after the mission if the mission does not end on the
//! surface by itself (as `gcs-scripts/fly_mission.py` does), and stops when the vehicle disarms
//! or at the time limit. The step boundary is the host's (`sim::vehicle`): datagrams in, the
//! autopilot's step, frames out, then the plant step; the ground station answers a frame at the
//! next boundary.

#![allow(deprecated)]

use anyhow::Context;
use firmware_core::autopilot::{Autopilot, BootConfig};
use firmware_core::params::{Param, ParamStore};
use mavlink::dialects::common::*;

use super::gcs::{self, Encoder};
use super::metrics::MissionLog;
use super::plan::{Item, Mission, MISSION_TYPE_MISSION};
use crate::bridge;
use crate::plant::{Plant, PlantState, VehicleParams};
use crate::scenario::{self, Sample};
use crate::sim::state_csv::{FirmwareView, StateCsv};

/// The ground station starts the upload this long after boot [s].
const UPLOAD_AT_S: f64 = 1.0;
/// Arming is retried this often while the pre-arm checks refuse [s], up to [`ARM_TRIES`] times.
const ARM_RETRY_S: f64 = 1.0;
const ARM_TRIES: u32 = 10;
/// Room for one outgoing frame.
const FRAME_BYTES: usize = 300;

/// A flown mission.
#[derive(Debug, Clone)]
pub struct MissionRun {
    /// Logged samples (log rate and every medium-mode change), when recording.
    pub samples: Vec<Sample>,
    /// STATUSTEXTs as (t [s], text).
    pub events: Vec<(f64, String)>,
    /// What the ground station saw.
    pub log: MissionLog,
    /// Simulated time flown [s].
    pub simulated_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Boot,
    /// Uploading `uploads()[k]`.
    Uploading(usize),
    Arming {
        next_s: f64,
    },
    WaitArmAck,
    Starting,
    WaitStartAck,
    Flying,
    Landing,
    Done,
}

/// One upload of the ground station: what it is called in messages, its MAV_MISSION_TYPE and
/// its items.
struct Upload<'a> {
    what: &'static str,
    mission_type: u8,
    items: &'a [Item],
}

/// The uploads in order: geofence, rally points (each if the plan has that section; an empty one
/// clears the vehicle's), then the mission.
fn uploads(mission: &Mission) -> Vec<Upload<'_>> {
    let extra = [
        ("geofence", super::plan::MISSION_TYPE_FENCE, &mission.fence),
        (
            "rally points",
            super::plan::MISSION_TYPE_RALLY,
            &mission.rally,
        ),
    ];
    extra
        .into_iter()
        .filter_map(|(what, mission_type, items)| {
            items.as_deref().map(|items| Upload {
                what,
                mission_type,
                items,
            })
        })
        .chain(std::iter::once(Upload {
            what: "mission",
            mission_type: MISSION_TYPE_MISSION,
            items: &mission.items,
        }))
        .collect()
}

/// MISSION_COUNT of `up`, or why it cannot be sent.
fn count_frame(enc: &mut Encoder, up: &Upload<'_>) -> Result<Vec<u8>, String> {
    let n = u16::try_from(up.items.len()).map_err(|_| {
        format!(
            "{}: {} items do not fit MISSION_COUNT",
            up.what,
            up.items.len()
        )
    })?;
    let msg = gcs::mission_count(n, up.mission_type).ok_or_else(|| {
        format!(
            "{}: mission type {} not in MAVLink",
            up.what, up.mission_type
        )
    })?;
    Ok(enc.frame(&msg))
}

/// Fly `mission` from `start` with plant parameters `vehicle` and firmware parameters
/// `firmware`, up to `time_limit_s` of simulated time, logging at `log_rate_hz`. `csv`, if
/// given, gets a state CSV row at every logged sample; `record` keeps the samples.
pub fn fly<W: std::io::Write>(
    mission: &Mission,
    vehicle: &VehicleParams,
    firmware: &ParamStore,
    start: PlantState,
    (time_limit_s, log_rate_hz): (f64, f64),
    record: bool,
    mut csv: Option<&mut StateCsv<W>>,
) -> anyhow::Result<MissionRun> {
    let (lat, lon, alt) = mission.home;
    let mut ap = Autopilot::new(BootConfig::new(gcs::VEHICLE_SYSID, lat, lon, alt));
    for p in Param::ALL {
        let v = firmware.get(p);
        if v.to_bits() != p.default_value().to_bits() {
            ap.set_param(p, v)
                .map_err(|e| anyhow::anyhow!("firmware refuses {p} = {v}: {e:?}"))?;
        }
    }
    let _ = ap.take_params_dirty();
    let mut plant = Plant::new(vehicle.clone(), start);
    let dt = vehicle.dt_s();
    let steps = (time_limit_s / dt).round() as u64;
    let log_every = ((1.0 / log_rate_hz) / dt).round().max(1.0) as u64;
    let mut enc = Encoder::default();
    let mut inbox: Vec<Vec<u8>> = Vec::new();
    let mut frame = [0u8; FRAME_BYTES];
    let mut phase = Phase::Boot;
    let mut log = MissionLog::default();
    let mut samples = Vec::new();
    let mut events = Vec::new();
    let mut next_hb_s = 0.0;
    let mut last_mode = None;
    let mut last_text = String::new();
    let uploads = uploads(mission);
    for n in 0..steps {
        let s = *plant.state();
        let t = s.t_s;
        let now_us = (t * 1e6).round() as u64;
        // The ground station's side of this boundary.
        if t >= next_hb_s {
            inbox.push(enc.frame(&gcs::heartbeat()));
            next_hb_s += 1.0;
        }
        let cmd = |c: MavCmd, p: &[f32]| {
            let mut a = [0.0f32; 7];
            a[..p.len()].copy_from_slice(p);
            gcs::command(c, a)
        };
        match phase {
            Phase::Boot if t >= UPLOAD_AT_S => match count_frame(&mut enc, &uploads[0]) {
                Ok(f) => {
                    inbox.push(f);
                    phase = Phase::Uploading(0);
                }
                Err(why) => {
                    log.setup_failure = Some((t, why));
                    phase = Phase::Done;
                }
            },
            Phase::Arming { next_s } if t >= next_s => {
                inbox.push(enc.frame(&cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, &[1.0])));
                phase = Phase::WaitArmAck;
            }
            Phase::Starting => {
                inbox.push(enc.frame(&cmd(MavCmd::MAV_CMD_MISSION_START, &[0.0, 0.0])));
                phase = Phase::WaitStartAck;
            }
            Phase::Flying if log.completed_s.is_some() && !mission.ends_itself() => {
                let nan = f32::NAN;
                inbox.push(enc.frame(&cmd(
                    MavCmd::MAV_CMD_NAV_LAND,
                    &[0.0, 0.0, 0.0, nan, nan, nan, nan],
                )));
                phase = Phase::Landing;
            }
            _ => {}
        }
        if matches!(phase, Phase::Flying | Phase::Landing) && !ap.is_armed() {
            log.disarmed_s = Some(t);
            phase = Phase::Done;
        }
        if phase == Phase::Done {
            break;
        }
        // 1. datagrams in, 2. the autopilot's step, 3. frames out.
        for d in inbox.drain(..) {
            ap.handle_datagram(now_us, 0, &d);
        }
        let fb = bridge::feedback_with_clearance(&s, plant.clearance_m());
        let act = ap.step(now_us, &fb);
        while let Some(len) = ap.poll_transmit(&mut frame) {
            let Some(msg) = gcs::decode(&frame[..len.min(FRAME_BYTES)]) else {
                continue;
            };
            match msg {
                MavMessage::STATUSTEXT(st) => {
                    last_text = gcs::text(&st);
                    events.push((t, last_text.clone()));
                    if last_text == "Mission complete" {
                        log.completed_s.get_or_insert(t);
                    }
                }
                MavMessage::MISSION_REQUEST_INT(r) => {
                    let Phase::Uploading(k) = phase else { continue };
                    let up = &uploads[k];
                    if r.mission_type as u8 != up.mission_type {
                        continue;
                    }
                    let n_items = up.items.len();
                    match up.items.get(usize::from(r.seq)) {
                        Some(item) => match gcs::mission_item(r.seq, item) {
                            Some(m) => inbox.push(enc.frame(&m)),
                            None => {
                                log.setup_failure = Some((
                                    t,
                                    format!(
                                        "{} item {} has a command or frame MAVLink lacks",
                                        up.what, r.seq
                                    ),
                                ));
                                phase = Phase::Done;
                            }
                        },
                        None => {
                            log.setup_failure = Some((
                                t,
                                format!(
                                    "vehicle asked for {} item {} of {n_items}",
                                    up.what, r.seq
                                ),
                            ));
                            phase = Phase::Done;
                        }
                    }
                }
                MavMessage::MISSION_ACK(a) => {
                    let Phase::Uploading(k) = phase else { continue };
                    let up = &uploads[k];
                    if a.mission_type as u8 != up.mission_type {
                        continue;
                    }
                    if a.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED {
                        log.setup_failure =
                            Some((t, format!("{} refused: {:?}", up.what, a.mavtype)));
                        phase = Phase::Done;
                    } else if let Some(next) = uploads.get(k + 1) {
                        match count_frame(&mut enc, next) {
                            Ok(f) => {
                                inbox.push(f);
                                phase = Phase::Uploading(k + 1);
                            }
                            Err(why) => {
                                log.setup_failure = Some((t, why));
                                phase = Phase::Done;
                            }
                        }
                    } else {
                        phase = Phase::Arming { next_s: t };
                    }
                }
                MavMessage::COMMAND_ACK(a) => match (a.command, phase) {
                    (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, Phase::WaitArmAck) => {
                        if a.result == MavResult::MAV_RESULT_ACCEPTED {
                            phase = Phase::Starting;
                        } else {
                            let tries = arm_tries(&events);
                            if tries >= ARM_TRIES {
                                log.setup_failure =
                                    Some((t, format!("arming refused {tries} times: {last_text}")));
                                phase = Phase::Done;
                            } else {
                                phase = Phase::Arming {
                                    next_s: t + ARM_RETRY_S,
                                };
                            }
                        }
                    }
                    (MavCmd::MAV_CMD_MISSION_START, Phase::WaitStartAck) => {
                        if a.result == MavResult::MAV_RESULT_ACCEPTED {
                            log.started_s = Some(t);
                            phase = Phase::Flying;
                        } else {
                            log.setup_failure =
                                Some((t, format!("MISSION_START {:?}: {last_text}", a.result)));
                            phase = Phase::Done;
                        }
                    }
                    _ => {}
                },
                MavMessage::MISSION_CURRENT(c)
                    if c.mission_state == MissionState::MISSION_STATE_COMPLETE
                        && log.started_s.is_some() =>
                {
                    log.completed_s.get_or_insert(t);
                }
                _ => {}
            }
        }
        // The state as logged: after this boundary's control step, before the plant step.
        let fc = ap.flight_controller();
        let mode = fc.medium();
        if (record || csv.is_some()) && (n % log_every == 0 || Some(mode) != last_mode) {
            let st = fc.status();
            let status = ap.status();
            let sp = status
                .setpoint
                .map(|sp| sp.position_enu_m.map(f64::from))
                .unwrap_or(st.target_enu_m.map(f64::from));
            let input = bridge::plant_input(&act);
            if record {
                samples.push(scenario::fly::sample(&s, fc, &input, (sp, sp)));
            }
            if let Some(csv) = csv.as_deref_mut() {
                let view = FirmwareView {
                    effort: Some(fc.last_effort()),
                    setpoint: status.setpoint.map(|sp| (sp.position_enu_m, sp.yaw_rad)),
                    target_enu_m: Some(st.target_enu_m),
                    attitude_sp_rad: Some(st.attitude_sp_rad),
                    medium: Some((mode.name(), mode.number())),
                    flight_mode: Some(status.mode.to_string()),
                    armed: Some(status.armed),
                };
                csv.write_row(&s, &act, plant.medium_columns(), &view, None)
                    .context("cannot write the state CSV")?;
            }
        }
        last_mode = Some(mode);
        plant.step(&bridge::plant_input(&act));
    }
    let simulated_s = plant.state().t_s;
    if phase != Phase::Done {
        log.timed_out_s = Some(simulated_s);
    }
    Ok(MissionRun {
        samples,
        events,
        log,
        simulated_s,
    })
}

/// Arming refusals so far (each refusal comes with an "Arming denied" STATUSTEXT).
fn arm_tries(events: &[(f64, String)]) -> u32 {
    events
        .iter()
        .filter(|(_, e)| e.starts_with("Arming denied"))
        .count() as u32
}
