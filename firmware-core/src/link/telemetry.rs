//! Telemetry contents: every streamed or requested message built from one plain-data
//! [`Snapshot`] of the vehicle. All ENU/FLU -> NED/FRD and local -> lat/lon conversions go
//! through [`crate::frames`]; nothing else here knows a frame convention.

use crate::feedback::{Actuators, Feedback};
use crate::frames::{self, GeoOrigin};
use crate::link::streams::id;
use crate::sensors::Sensors;
use mavlink::dialects::common::*;

/// Water density used for the hydrostatic pressure [kg/m^3] (fresh water, the paper's value).
pub const WATER_DENSITY_KG_M3: f32 = 1000.0;
/// Air density near the surface [kg/m^3] (ISA sea level).
pub const AIR_DENSITY_KG_M3: f32 = 1.225;
/// Standard gravity [m/s^2].
pub const GRAVITY_M_S2: f32 = 9.80665;
/// Pressure at the water surface [hPa] (ISA sea level, as ArduSub's surface reference).
pub const SURFACE_PRESSURE_HPA: f32 = 1013.25;
/// Rotor speed shown as full PWM [rad/s]: Omega_max = 8500 rpm (model spec).
pub const OMEGA_MAX_RAD_S: f32 = 8500.0 * 2.0 * core::f32::consts::PI / 60.0;
/// MAV_TYPE sent in HEARTBEAT: a quadrotor (QGroundControl and MAVSDK treat it as a multicopter).
pub const MAV_TYPE: MavType = MavType::MAV_TYPE_QUADROTOR;
/// MAV_AUTOPILOT sent in HEARTBEAT: PX4, whose custom_mode layout and byte-wise parameter
/// encoding the vehicle speaks, so stock pymavlink, MAVProxy, MAVSDK and QGroundControl decode
/// both (docs/mavlink.md, "Identity").
pub const MAV_AUTOPILOT: MavAutopilot = MavAutopilot::MAV_AUTOPILOT_PX4;
/// AVAILABLE_MODES_MONITOR.seq: the set of modes never changes after boot.
pub const MODES_SEQ: u8 = 0;
/// Firmware version in AUTOPILOT_VERSION (major.minor.patch, dev build).
pub const FLIGHT_SW_VERSION: u32 = 1 << 16;

/// Protocol capabilities announced in AUTOPILOT_VERSION.
pub fn capabilities() -> MavProtocolCapability {
    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_FTP
}

/// State of the simple battery model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryState {
    /// Pack voltage [V].
    pub voltage_v: f32,
    /// Current drawn [A].
    pub current_a: f32,
    /// Charge used [mAh].
    pub consumed_mah: f32,
    /// Charge left [%].
    pub remaining_pct: f32,
    /// Series cells.
    pub cells: u8,
}

/// The geofence as the telemetry shows it: FENCE_STATUS and the SYS_STATUS geofence bits.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FenceTelemetry {
    /// Something to enforce: fence items or a vertical limit.
    pub present: bool,
    /// FENCE_ENABLE.
    pub enabled: bool,
    /// Breached now.
    pub breached: bool,
    /// FENCE_STATUS as it should be sent.
    pub status: FENCE_STATUS_DATA,
}

/// The navigation target the controller tracks, for POSITION_TARGET_LOCAL_NED.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetSnapshot {
    /// Position, ENU [m].
    pub position_enu_m: [f32; 3],
    /// Velocity feed-forward, ENU [m/s].
    pub velocity_enu_m_s: [f32; 3],
    /// Yaw, paper convention [rad].
    pub yaw_rad: f32,
}

/// Everything the telemetry needs, copied out of the autopilot once per message.
#[derive(Clone, Debug)]
pub struct Snapshot<'a> {
    /// Simulated time since boot [us].
    pub now_us: u64,
    /// UNIX time at boot [us].
    pub unix_time_at_boot_us: u64,
    /// Latest feedback; None before the first control step.
    pub fb: Option<&'a Feedback>,
    /// Latest sensor readings (specific force, GNSS fix).
    pub sensors: Sensors,
    /// Local frame origin on the water surface.
    pub origin: &'a GeoOrigin,
    /// Home, local ENU [m] (on the surface: z = 0).
    pub home_enu_m: [f32; 3],
    /// Armed.
    pub armed: bool,
    /// PX4-encoded custom mode of the flight mode.
    pub custom_mode: u32,
    /// Extra base-mode flags of the flight mode (AUTO/GUIDED).
    pub mode_flags: MavModeFlag,
    /// MAVLink standard mode of the flight mode (CURRENT_MODE).
    pub standard_mode: MavStandardMode,
    /// MAV_STATE.
    pub system_status: MavState,
    /// Landed state.
    pub landed_state: MavLandedState,
    /// Pre-arm checks pass.
    pub armable: bool,
    /// Battery model.
    pub battery: BatteryState,
    /// Last actuator commands.
    pub actuators: Actuators,
    /// Mission progress (MISSION_CURRENT as the mission service reports it).
    pub mission: MISSION_CURRENT_DATA,
    /// Current navigation target, if navigating.
    pub target: Option<TargetSnapshot>,
    /// Frames received and accepted by the link layer since boot.
    pub frames_received: u32,
    /// Frames (or runs of unreadable bytes) the link layer dropped since boot.
    pub frames_dropped: u32,
    /// The geofence.
    pub fence: FenceTelemetry,
}

impl Snapshot<'_> {
    fn time_boot_ms(&self) -> u32 {
        (self.now_us / 1000) as u32
    }

    fn fb(&self) -> Feedback {
        self.fb.copied().unwrap_or(Feedback::at_rest())
    }

    /// A GNSS fix on a valid position.
    fn gps_fix(&self) -> bool {
        self.sensors.gps_fix && self.position_valid()
    }

    fn position_valid(&self) -> bool {
        self.fb.is_some_and(|f| {
            f.position_enu_m.iter().all(|v| v.is_finite())
                && f.velocity_enu_m_s.iter().all(|v| v.is_finite())
        })
    }

    fn euler_ned(&self) -> [f32; 3] {
        frames::euler_enu_flu_to_ned_frd(self.fb().euler_rad)
    }

    fn heading_cdeg(&self) -> u16 {
        let mut deg = self.euler_ned()[2].to_degrees();
        if deg < 0.0 {
            deg += 360.0;
        }
        ((deg * 100.0) as u32 % 36000) as u16
    }
}

/// Temperature the IMU and pressure sensor report [degC] (not modelled: the SCALED_PRESSURE
/// value).
const SENSOR_TEMPERATURE_C: f32 = 20.0;
/// Earth's magnetic field the magnetometer reads, ENU [gauss]: 0.21 G north, 0.43 G down (a
/// mid-latitude field; the vehicle has no magnetic model, the field only gives heading).
const MAG_FIELD_ENU_GAUSS: [f32; 3] = [0.0, 0.21, -0.43];

/// The IMU's readings in MAVLink's body frame (FRD).
struct Imu {
    /// Specific force [m/s^2]: (0, 0, -g) at rest, as PX4 reports it.
    accel_frd_m_s2: [f32; 3],
    /// Magnetic field [gauss].
    mag_frd_gauss: [f32; 3],
}

impl Imu {
    fn of(s: &Snapshot<'_>) -> Self {
        let q = s.fb().attitude_q;
        Self {
            accel_frd_m_s2: frames::flu_to_frd(s.sensors.specific_force_body_m_s2),
            mag_frd_gauss: frames::flu_to_frd(frames::enu_to_body(q, MAG_FIELD_ENU_GAUSS)),
        }
    }
}

fn lat_lon_e7(lat_deg: f64, lon_deg: f64) -> (i32, i32) {
    ((lat_deg * 1e7) as i32, (lon_deg * 1e7) as i32)
}

/// Hydrostatic (underwater) or barometric (in air, linearised near the surface) pressure at
/// altitude `h_m` above the surface [hPa]: p = p0 + rho_w g depth below the surface, so a
/// ground station that reads depth from SCALED_PRESSURE, as ArduSub's, sees the true depth.
pub fn pressure_hpa(h_m: f32) -> f32 {
    if h_m < 0.0 {
        SURFACE_PRESSURE_HPA + WATER_DENSITY_KG_M3 * GRAVITY_M_S2 * (-h_m) / 100.0
    } else {
        SURFACE_PRESSURE_HPA - AIR_DENSITY_KG_M3 * GRAVITY_M_S2 * h_m / 100.0
    }
}

/// PWM [us] of a rotor speed command: 1000 at rest, 2000 at Omega_max.
pub fn motor_pwm(omega_rad_s: f32) -> u16 {
    let f = omega_rad_s / OMEGA_MAX_RAD_S;
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    (1000.0 + 1000.0 * f) as u16
}

/// PWM [us] of an arm angle command: 1000 in the air configuration, 2000 in the water one.
pub fn arm_pwm(angle_rad: f32) -> u16 {
    let f = angle_rad / core::f32::consts::PI;
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    (1000.0 + 1000.0 * f) as u16
}

/// rpm of a rotor speed [rad/s]: Omega 60 / (2 pi) (model spec: the paper's figures are not).
pub fn rpm(omega_rad_s: f32) -> i32 {
    (omega_rad_s * 60.0 / (2.0 * core::f32::consts::PI)) as i32
}

/// SYS_STATUS.drop_rate_comm: the share of received frames the link layer dropped since boot
/// [c%, 0..10000].
fn drop_rate_c_pct(received: u32, dropped: u32) -> u16 {
    let total = received as u64 + dropped as u64;
    if total == 0 {
        return 0;
    }
    (dropped as u64 * 10_000 / total) as u16
}

/// The SYS_STATUS geofence bits (present, enabled, healthy) as ArduPilot sets them: present
/// with something to enforce, enabled when also FENCE_ENABLE, healthy unless enabled and
/// breached (so a vehicle without a fence is healthy: no "fence breach" in MAVProxy).
fn geofence_bits(f: &FenceTelemetry) -> [bool; 3] {
    let enabled = f.present && f.enabled;
    [f.present, enabled, !(enabled && f.breached)]
}

/// Sensor bits present, enabled and healthy in SYS_STATUS.
fn sensors() -> MavSysStatusSensor {
    MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_YAW_POSITION
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        | MavSysStatusSensor::MAV_SYS_STATUS_AHRS
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_BATTERY
        | MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK
}

/// HEARTBEAT.
pub fn heartbeat(s: &Snapshot<'_>) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | s.mode_flags;
    if s.armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: s.custom_mode,
        mavtype: MAV_TYPE,
        autopilot: MAV_AUTOPILOT,
        base_mode: base,
        system_status: s.system_status,
        mavlink_version: 3,
    })
}

/// CURRENT_MODE (sent with every HEARTBEAT). The intended mode is not tracked apart from the
/// current one: 0, "unknown".
pub fn current_mode(s: &Snapshot<'_>) -> MavMessage {
    MavMessage::CURRENT_MODE(CURRENT_MODE_DATA {
        custom_mode: s.custom_mode,
        intended_custom_mode: 0,
        standard_mode: s.standard_mode,
    })
}

/// One mode of the vehicle's list, for AVAILABLE_MODES.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeInfo {
    /// HEARTBEAT.custom_mode of the mode.
    pub custom_mode: u32,
    /// Its standard mode (NON_STANDARD when it has none).
    pub standard_mode: MavStandardMode,
    /// Properties.
    pub properties: MavModeProperty,
    /// Name of a non-standard mode ("" for standard ones).
    pub name: &'static str,
}

/// AVAILABLE_MODES of `mode`, number `index` (from 1) of `count` modes.
pub fn available_mode(mode: &ModeInfo, index: u8, count: u8) -> MavMessage {
    MavMessage::AVAILABLE_MODES(AVAILABLE_MODES_DATA {
        custom_mode: mode.custom_mode,
        properties: mode.properties,
        number_modes: count,
        mode_index: index,
        standard_mode: mode.standard_mode,
        mode_name: mode.name.into(),
    })
}

/// AVAILABLE_MODES_MONITOR.
pub fn available_modes_monitor() -> MavMessage {
    MavMessage::AVAILABLE_MODES_MONITOR(AVAILABLE_MODES_MONITOR_DATA { seq: MODES_SEQ })
}

/// AUTOPILOT_VERSION.
pub fn autopilot_version(system_id: u8) -> MavMessage {
    let mut custom = [0u8; 8];
    custom.copy_from_slice(b"uauvsitl");
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: capabilities(),
        uid: 0x5541_5556_0000_0000 | system_id as u64,
        flight_sw_version: FLIGHT_SW_VERSION,
        middleware_sw_version: 0,
        os_sw_version: 0,
        board_version: 0,
        vendor_id: 0,
        product_id: 0,
        flight_custom_version: custom,
        middleware_custom_version: [0; 8],
        os_custom_version: [0; 8],
        uid2: [0; 18],
    })
}

/// Build message `msg_id` of the stream table (or HOME_POSITION etc. on request).
pub fn build(msg_id: u32, s: &Snapshot<'_>) -> Option<MavMessage> {
    let fb = s.fb();
    let t_ms = s.time_boot_ms();
    let pos_ned = frames::enu_to_ned(fb.position_enu_m);
    let vel_ned = frames::enu_to_ned(fb.velocity_enu_m_s);
    let euler = s.euler_ned();
    let rates_frd = frames::flu_to_frd(fb.rates_body_rad_s);
    let h_m = fb.altitude_m();
    let (lat, lon, alt_amsl) = s.origin.to_global(fb.position_enu_m);
    let (lat_e7, lon_e7) = lat_lon_e7(lat, lon);
    let home_alt_amsl = s.origin.alt_amsl_m + s.home_enu_m[2];
    let ground_speed = libm::sqrtf(vel_ned[0] * vel_ned[0] + vel_ned[1] * vel_ned[1]);
    let msg = match msg_id {
        id::SYS_STATUS => {
            let all = sensors();
            let mut health = all;
            if !(s.armable || s.armed) {
                health.remove(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK);
            }
            if !s.position_valid() {
                health.remove(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS);
                health.remove(MavSysStatusSensor::MAV_SYS_STATUS_AHRS);
            }
            if !s.gps_fix() {
                health.remove(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS);
            }
            let (mut present, mut enabled) = (all, all);
            let g = MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;
            let [p, e, h] = geofence_bits(&s.fence);
            present.set(g, p);
            enabled.set(g, e);
            health.set(g, h);
            MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                onboard_control_sensors_present: present,
                onboard_control_sensors_enabled: enabled,
                onboard_control_sensors_health: health,
                load: 0,
                voltage_battery: (s.battery.voltage_v * 1000.0) as u16,
                current_battery: (s.battery.current_a * 100.0) as i16,
                drop_rate_comm: drop_rate_c_pct(s.frames_received, s.frames_dropped),
                errors_comm: u16::try_from(s.frames_dropped).unwrap_or(u16::MAX),
                errors_count1: 0,
                errors_count2: 0,
                errors_count3: 0,
                errors_count4: 0,
                battery_remaining: s.battery.remaining_pct as i8,
                onboard_control_sensors_present_extended: MavSysStatusSensorExtended::empty(),
                onboard_control_sensors_enabled_extended: MavSysStatusSensorExtended::empty(),
                onboard_control_sensors_health_extended: MavSysStatusSensorExtended::empty(),
            })
        }
        id::SYSTEM_TIME => MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
            time_unix_usec: s.unix_time_at_boot_us.saturating_add(s.now_us),
            time_boot_ms: t_ms,
        }),
        id::GPS_RAW_INT => {
            // Estimator-free SITL: the true position is the fix, also underwater (documented),
            // unless the receiver failed (injected): no fix.
            let valid = s.gps_fix();
            let mut cog = libm::atan2f(vel_ned[1], vel_ned[0]).to_degrees();
            if cog < 0.0 {
                cog += 360.0;
            }
            MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                time_usec: s.now_us,
                lat: lat_e7,
                lon: lon_e7,
                alt: (alt_amsl * 1000.0) as i32,
                eph: 100,
                epv: 100,
                vel: (ground_speed * 100.0) as u16,
                cog: (cog * 100.0) as u16,
                fix_type: if valid {
                    GpsFixType::GPS_FIX_TYPE_3D_FIX
                } else {
                    GpsFixType::GPS_FIX_TYPE_NO_FIX
                },
                satellites_visible: if valid { 12 } else { 0 },
                alt_ellipsoid: (alt_amsl * 1000.0) as i32,
                h_acc: 500,
                v_acc: 500,
                vel_acc: 100,
                hdg_acc: 0,
                yaw: 0,
            })
        }
        id::HIGHRES_IMU => {
            let imu = Imu::of(s);
            MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
                time_usec: s.now_us,
                xacc: imu.accel_frd_m_s2[0],
                yacc: imu.accel_frd_m_s2[1],
                zacc: imu.accel_frd_m_s2[2],
                xgyro: rates_frd[0],
                ygyro: rates_frd[1],
                zgyro: rates_frd[2],
                xmag: imu.mag_frd_gauss[0],
                ymag: imu.mag_frd_gauss[1],
                zmag: imu.mag_frd_gauss[2],
                abs_pressure: pressure_hpa(h_m),
                diff_pressure: 0.0,
                pressure_alt: alt_amsl,
                temperature: SENSOR_TEMPERATURE_C,
                fields_updated: HighresImuUpdatedFlags::all(),
                id: 0,
            })
        }
        id::SCALED_IMU | id::RAW_IMU => {
            // mG, mrad/s, mgauss (RAW_IMU in the same units: a sensor already scaled).
            let imu = Imu::of(s);
            let sat = |v: f32| {
                if v.is_finite() {
                    v.clamp(i16::MIN as f32, i16::MAX as f32) as i16
                } else {
                    0
                }
            };
            let acc = imu.accel_frd_m_s2.map(|a| sat(a / GRAVITY_M_S2 * 1000.0));
            let gyro = rates_frd.map(|w| sat(w * 1000.0));
            let mag = imu.mag_frd_gauss.map(|m| sat(m * 1000.0));
            let temperature = (SENSOR_TEMPERATURE_C * 100.0) as i16;
            if msg_id == id::SCALED_IMU {
                MavMessage::SCALED_IMU(SCALED_IMU_DATA {
                    time_boot_ms: t_ms,
                    xacc: acc[0],
                    yacc: acc[1],
                    zacc: acc[2],
                    xgyro: gyro[0],
                    ygyro: gyro[1],
                    zgyro: gyro[2],
                    xmag: mag[0],
                    ymag: mag[1],
                    zmag: mag[2],
                    temperature,
                })
            } else {
                MavMessage::RAW_IMU(RAW_IMU_DATA {
                    time_usec: s.now_us,
                    xacc: acc[0],
                    yacc: acc[1],
                    zacc: acc[2],
                    xgyro: gyro[0],
                    ygyro: gyro[1],
                    zgyro: gyro[2],
                    xmag: mag[0],
                    ymag: mag[1],
                    zmag: mag[2],
                    id: 0,
                    temperature,
                })
            }
        }
        id::SCALED_PRESSURE => MavMessage::SCALED_PRESSURE(SCALED_PRESSURE_DATA {
            time_boot_ms: t_ms,
            press_abs: pressure_hpa(h_m),
            press_diff: 0.0,
            temperature: 2000,
            temperature_press_diff: 0,
        }),
        id::ATTITUDE => MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: t_ms,
            roll: euler[0],
            pitch: euler[1],
            yaw: euler[2],
            rollspeed: rates_frd[0],
            pitchspeed: rates_frd[1],
            yawspeed: rates_frd[2],
        }),
        id::ATTITUDE_QUATERNION => {
            let q = frames::quaternion_from_euler(euler);
            MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                time_boot_ms: t_ms,
                q1: q[0],
                q2: q[1],
                q3: q[2],
                q4: q[3],
                rollspeed: rates_frd[0],
                pitchspeed: rates_frd[1],
                yawspeed: rates_frd[2],
                repr_offset_q: [0.0; 4],
            })
        }
        id::LOCAL_POSITION_NED => MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: t_ms,
            x: pos_ned[0],
            y: pos_ned[1],
            z: pos_ned[2],
            vx: vel_ned[0],
            vy: vel_ned[1],
            vz: vel_ned[2],
        }),
        id::GLOBAL_POSITION_INT => MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: t_ms,
            lat: lat_e7,
            lon: lon_e7,
            alt: (alt_amsl * 1000.0) as i32,
            relative_alt: ((alt_amsl - home_alt_amsl) * 1000.0) as i32,
            vx: (vel_ned[0] * 100.0) as i16,
            vy: (vel_ned[1] * 100.0) as i16,
            vz: (vel_ned[2] * 100.0) as i16,
            hdg: s.heading_cdeg(),
        }),
        id::SERVO_OUTPUT_RAW => {
            let w = s.actuators.rotor_omega_cmd_rad_s;
            let arm = arm_pwm(s.actuators.arm_angle_cmd_rad);
            MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
                time_usec: s.now_us as u32,
                servo1_raw: motor_pwm(w[0]),
                servo2_raw: motor_pwm(w[1]),
                servo3_raw: motor_pwm(w[2]),
                servo4_raw: motor_pwm(w[3]),
                servo5_raw: arm,
                servo6_raw: arm,
                servo7_raw: arm,
                servo8_raw: arm,
                port: 0,
                servo9_raw: 0,
                servo10_raw: 0,
                servo11_raw: 0,
                servo12_raw: 0,
                servo13_raw: 0,
                servo14_raw: 0,
                servo15_raw: 0,
                servo16_raw: 0,
            })
        }
        id::MISSION_CURRENT => MavMessage::MISSION_CURRENT(s.mission.clone()),
        id::VFR_HUD => {
            let w = s.actuators.rotor_omega_cmd_rad_s;
            let throttle =
                (w.iter().sum::<f32>() / 4.0 / OMEGA_MAX_RAD_S * 100.0).clamp(0.0, 100.0);
            MavMessage::VFR_HUD(VFR_HUD_DATA {
                airspeed: ground_speed,
                groundspeed: ground_speed,
                alt: alt_amsl,
                climb: fb.velocity_enu_m_s[2],
                heading: (s.heading_cdeg() / 100) as i16,
                throttle: throttle as u16,
            })
        }
        id::POSITION_TARGET_LOCAL_NED => {
            let t = s.target?;
            let p = frames::enu_to_ned(t.position_enu_m);
            let v = frames::enu_to_ned(t.velocity_enu_m_s);
            let yaw = frames::euler_enu_flu_to_ned_frd([0.0, 0.0, t.yaw_rad])[2];
            MavMessage::POSITION_TARGET_LOCAL_NED(POSITION_TARGET_LOCAL_NED_DATA {
                time_boot_ms: t_ms,
                x: p[0],
                y: p[1],
                z: p[2],
                vx: v[0],
                vy: v[1],
                vz: v[2],
                afx: 0.0,
                afy: 0.0,
                afz: 0.0,
                yaw,
                yaw_rate: 0.0,
                type_mask: PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE
                    | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE
                    | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
                    | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            })
        }
        id::BATTERY_STATUS => {
            let b = &s.battery;
            let mut voltages = [u16::MAX; 10];
            let cells = b.cells.clamp(1, 10) as usize;
            for v in voltages.iter_mut().take(cells) {
                *v = (b.voltage_v / cells as f32 * 1000.0) as u16;
            }
            MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
                current_consumed: b.consumed_mah as i32,
                energy_consumed: -1,
                temperature: i16::MAX,
                voltages,
                current_battery: (b.current_a * 100.0) as i16,
                id: 0,
                battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
                mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
                battery_remaining: b.remaining_pct as i8,
                time_remaining: 0,
                charge_state: if b.remaining_pct > 20.0 {
                    MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK
                } else {
                    MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_LOW
                },
                voltages_ext: [0; 4],
                mode: MavBatteryMode::MAV_BATTERY_MODE_UNKNOWN,
                fault_bitmask: MavBatteryFault::empty(),
            })
        }
        id::AUTOPILOT_VERSION => autopilot_version(0),
        id::EXTENDED_SYS_STATE => MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
            vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
            landed_state: s.landed_state,
        }),
        id::HOME_POSITION => {
            let (hlat, hlon, halt) = s.origin.to_global(s.home_enu_m);
            let (hlat_e7, hlon_e7) = lat_lon_e7(hlat, hlon);
            let h = frames::enu_to_ned(s.home_enu_m);
            MavMessage::HOME_POSITION(HOME_POSITION_DATA {
                latitude: hlat_e7,
                longitude: hlon_e7,
                altitude: (halt * 1000.0) as i32,
                x: h[0],
                y: h[1],
                z: h[2],
                q: [1.0, 0.0, 0.0, 0.0],
                approach_x: 0.0,
                approach_y: 0.0,
                approach_z: 0.0,
                time_usec: s.now_us,
            })
        }
        id::ESC_STATUS => {
            let w = fb.rotor_omega_rad_s;
            let per_motor_a = s.battery.current_a / 4.0;
            MavMessage::ESC_STATUS(ESC_STATUS_DATA {
                time_usec: s.now_us,
                rpm: [rpm(w[0]), rpm(w[1]), rpm(w[2]), rpm(w[3])],
                voltage: [s.battery.voltage_v; 4],
                current: [per_motor_a; 4],
                index: 0,
            })
        }
        id::FENCE_STATUS => MavMessage::FENCE_STATUS(s.fence.status.clone()),
        _ => return None,
    };
    Some(msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn origin() -> GeoOrigin {
        GeoOrigin {
            lat_deg: 38.867,
            lon_deg: 121.531,
            alt_amsl_m: 0.0,
        }
    }

    fn battery() -> BatteryState {
        BatteryState {
            voltage_v: 16.0,
            current_a: 2.0,
            consumed_mah: 10.0,
            remaining_pct: 99.0,
            cells: 4,
        }
    }

    fn snapshot<'a>(fb: Option<&'a Feedback>, o: &'a GeoOrigin) -> Snapshot<'a> {
        Snapshot {
            now_us: 2_000_000,
            unix_time_at_boot_us: 1_700_000_000_000_000,
            fb,
            sensors: Sensors::at_rest(),
            origin: o,
            home_enu_m: [0.0; 3],
            armed: false,
            custom_mode: 0x0304_0000,
            mode_flags: MavModeFlag::empty(),
            standard_mode: MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD,
            system_status: MavState::MAV_STATE_STANDBY,
            landed_state: MavLandedState::MAV_LANDED_STATE_ON_GROUND,
            armable: true,
            battery: battery(),
            actuators: Actuators::idle(0.0),
            mission: MISSION_CURRENT_DATA::default(),
            target: None,
            frames_received: 0,
            frames_dropped: 0,
            fence: FenceTelemetry::default(),
        }
    }

    #[test]
    fn test_underwater_depth_reads_in_global_position_and_pressure() {
        let o = origin();
        let mut fb = Feedback::at_rest();
        fb.position_enu_m = [1.0, 2.0, -3.5];
        fb.velocity_enu_m_s = [0.0, 0.0, -0.5];
        let s = snapshot(Some(&fb), &o);
        let Some(MavMessage::GLOBAL_POSITION_INT(g)) = build(id::GLOBAL_POSITION_INT, &s) else {
            panic!()
        };
        assert_eq!(g.relative_alt, -3500);
        assert_eq!(g.vz, 50, "descending is positive down");
        let Some(MavMessage::SCALED_PRESSURE(p)) = build(id::SCALED_PRESSURE, &s) else {
            panic!()
        };
        // ArduSub-style depth: (p - p0) / (rho g).
        let depth =
            (p.press_abs - SURFACE_PRESSURE_HPA) * 100.0 / (WATER_DENSITY_KG_M3 * GRAVITY_M_S2);
        assert!((depth - 3.5).abs() < 1e-3, "{depth}");
        let Some(MavMessage::LOCAL_POSITION_NED(l)) = build(id::LOCAL_POSITION_NED, &s) else {
            panic!()
        };
        assert_eq!((l.x, l.y, l.z), (2.0, 1.0, 3.5));
    }

    #[test]
    fn test_sys_status_health_follows_armable_and_position() {
        let o = origin();
        let fb = Feedback::at_rest();
        let mut s = snapshot(None, &o);
        let health = |s: &Snapshot<'_>| match build(id::SYS_STATUS, s) {
            Some(MavMessage::SYS_STATUS(d)) => (
                d.onboard_control_sensors_present,
                d.onboard_control_sensors_health,
            ),
            _ => panic!(),
        };
        let (present, h) = health(&s);
        assert!(present.contains(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS));
        assert!(!h.contains(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS));
        s.fb = Some(&fb);
        let (_, h) = health(&s);
        assert!(h.contains(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS));
        assert!(h.contains(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK));
        s.armable = false;
        let (_, h) = health(&s);
        assert!(!h.contains(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK));
    }

    #[test]
    fn test_sys_status_geofence_bits_as_ardupilot() {
        let g = |f: &FenceTelemetry| geofence_bits(f);
        let none = FenceTelemetry::default();
        // No fence: not present, not enabled, healthy (MAVProxy then says nothing).
        assert_eq!(g(&none), [false, false, true]);
        let fence = FenceTelemetry {
            present: true,
            enabled: true,
            ..none.clone()
        };
        assert_eq!(g(&fence), [true, true, true]);
        let breached = FenceTelemetry {
            breached: true,
            ..fence.clone()
        };
        assert_eq!(g(&breached), [true, true, false]);
        // Disabled: present, not enabled, healthy whatever the position.
        let off = FenceTelemetry {
            enabled: false,
            ..breached.clone()
        };
        assert_eq!(g(&off), [true, false, true]);
        let o = origin();
        let mut s = snapshot(None, &o);
        s.fence = breached;
        let Some(MavMessage::SYS_STATUS(d)) = build(id::SYS_STATUS, &s) else {
            panic!()
        };
        let bit = MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;
        assert!(d.onboard_control_sensors_present.contains(bit));
        assert!(d.onboard_control_sensors_enabled.contains(bit));
        assert!(!d.onboard_control_sensors_health.contains(bit));
    }

    #[test]
    fn test_sys_status_reports_dropped_frames_saturating() {
        let o = origin();
        let mut s = snapshot(None, &o);
        let comm = |s: &Snapshot<'_>| match build(id::SYS_STATUS, s) {
            Some(MavMessage::SYS_STATUS(d)) => (d.errors_comm, d.drop_rate_comm),
            _ => panic!(),
        };
        assert_eq!(comm(&s), (0, 0), "nothing received yet");
        s.frames_received = 300;
        s.frames_dropped = 100;
        assert_eq!(comm(&s), (100, 2500), "100 of 400 dropped: 25.00 %");
        s.frames_received = 0;
        s.frames_dropped = 70_000;
        assert_eq!(comm(&s), (u16::MAX, 10_000), "saturates");
        s.frames_received = u32::MAX;
        s.frames_dropped = u32::MAX;
        assert_eq!(comm(&s), (u16::MAX, 5_000), "no overflow");
    }

    #[test]
    fn test_rpm_and_pwm_scales() {
        assert_eq!(rpm(2.0 * core::f32::consts::PI), 60);
        assert_eq!(motor_pwm(0.0), 1000);
        assert_eq!(motor_pwm(OMEGA_MAX_RAD_S * 2.0), 2000);
        assert_eq!(arm_pwm(core::f32::consts::PI), 2000);
        assert_eq!(motor_pwm(f32::NAN), 1000);
    }

    #[test]
    fn test_every_stream_builds() {
        let o = origin();
        let fb = Feedback::at_rest();
        let s = snapshot(Some(&fb), &o);
        for def in crate::link::streams::STREAMS.iter() {
            if def.msg_id == id::POSITION_TARGET_LOCAL_NED {
                continue;
            }
            let m = build(def.msg_id, &s).unwrap();
            assert_eq!(mavlink::Message::message_id(&m), def.msg_id);
        }
    }
}
