//! Telemetry stream scheduling: which messages the vehicle sends unasked, at what default
//! interval, and the per-message overrides of MAV_CMD_SET_MESSAGE_INTERVAL. Time is the
//! simulated clock of `Autopilot::step`; the message contents are built elsewhere.

/// A stream: message id and its default interval [us] (0 = off by default).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StreamDef {
    /// MAVLink message id.
    pub msg_id: u32,
    /// Default interval [us]; 0 means not streamed unless asked.
    pub default_interval_us: u32,
}

const fn hz(msg_id: u32, rate_hz: u32) -> StreamDef {
    StreamDef {
        msg_id,
        default_interval_us: match 1_000_000u32.checked_div(rate_hz) {
            Some(us) => us,
            None => 0,
        },
    }
}

/// Message ids used by the table (common.xml).
pub mod id {
    /// SYS_STATUS.
    pub const SYS_STATUS: u32 = 1;
    /// SYSTEM_TIME.
    pub const SYSTEM_TIME: u32 = 2;
    /// GPS_RAW_INT.
    pub const GPS_RAW_INT: u32 = 24;
    /// SCALED_PRESSURE.
    pub const SCALED_PRESSURE: u32 = 29;
    /// ATTITUDE.
    pub const ATTITUDE: u32 = 30;
    /// ATTITUDE_QUATERNION.
    pub const ATTITUDE_QUATERNION: u32 = 31;
    /// LOCAL_POSITION_NED.
    pub const LOCAL_POSITION_NED: u32 = 32;
    /// GLOBAL_POSITION_INT.
    pub const GLOBAL_POSITION_INT: u32 = 33;
    /// SERVO_OUTPUT_RAW.
    pub const SERVO_OUTPUT_RAW: u32 = 36;
    /// MISSION_CURRENT.
    pub const MISSION_CURRENT: u32 = 42;
    /// VFR_HUD.
    pub const VFR_HUD: u32 = 74;
    /// POSITION_TARGET_LOCAL_NED.
    pub const POSITION_TARGET_LOCAL_NED: u32 = 85;
    /// BATTERY_STATUS.
    pub const BATTERY_STATUS: u32 = 147;
    /// AUTOPILOT_VERSION.
    pub const AUTOPILOT_VERSION: u32 = 148;
    /// EXTENDED_SYS_STATE.
    pub const EXTENDED_SYS_STATE: u32 = 245;
    /// HOME_POSITION.
    pub const HOME_POSITION: u32 = 242;
    /// ESC_STATUS.
    pub const ESC_STATUS: u32 = 291;
    /// FENCE_STATUS.
    pub const FENCE_STATUS: u32 = 162;
    /// HIGHRES_IMU.
    pub const HIGHRES_IMU: u32 = 105;
    /// SCALED_IMU.
    pub const SCALED_IMU: u32 = 26;
    /// RAW_IMU.
    pub const RAW_IMU: u32 = 27;
}

/// Streams sent by default, at rates of simulated time (ArduSub/PX4-like, kept modest so a
/// pure-Python client keeps up at high speedups). HEARTBEAT is sent at 1 Hz outside this table.
/// The IMU streams are off unless asked (SET_MESSAGE_INTERVAL, as MAVSDK's `set_rate_imu`).
pub const STREAMS: [StreamDef; 21] = [
    hz(id::SYS_STATUS, 2),
    hz(id::SYSTEM_TIME, 1),
    hz(id::GPS_RAW_INT, 2),
    hz(id::SCALED_PRESSURE, 4),
    hz(id::ATTITUDE, 10),
    hz(id::ATTITUDE_QUATERNION, 10),
    hz(id::LOCAL_POSITION_NED, 10),
    hz(id::GLOBAL_POSITION_INT, 10),
    hz(id::SERVO_OUTPUT_RAW, 4),
    hz(id::MISSION_CURRENT, 1),
    hz(id::VFR_HUD, 4),
    hz(id::POSITION_TARGET_LOCAL_NED, 0),
    hz(id::BATTERY_STATUS, 1),
    hz(id::EXTENDED_SYS_STATE, 2),
    hz(id::HOME_POSITION, 1),
    hz(id::ESC_STATUS, 4),
    hz(id::AUTOPILOT_VERSION, 0),
    hz(id::FENCE_STATUS, 1),
    hz(id::HIGHRES_IMU, 0),
    hz(id::SCALED_IMU, 0),
    hz(id::RAW_IMU, 0),
];

/// Shortest interval honoured [us]; faster requests are clamped (one frame per step at most).
pub const MIN_INTERVAL_US: u32 = 10_000;

/// Why an interval request was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntervalError {
    /// The message is not one this vehicle can stream.
    UnknownMessage,
    /// Interval below -1 or not finite.
    BadInterval,
}

/// Next-due times and intervals of every stream.
#[derive(Clone, Debug)]
pub struct StreamScheduler {
    interval_us: [u32; STREAMS.len()],
    next_due_us: [u64; STREAMS.len()],
}

impl Default for StreamScheduler {
    fn default() -> Self {
        Self::new()
    }
}

impl StreamScheduler {
    /// Every stream at its default rate, staggered by a few milliseconds so they do not all fall
    /// on one step.
    pub fn new() -> Self {
        let mut s = Self {
            interval_us: [0; STREAMS.len()],
            next_due_us: [0; STREAMS.len()],
        };
        for (i, def) in STREAMS.iter().enumerate() {
            s.interval_us[i] = def.default_interval_us;
            s.next_due_us[i] = i as u64 * 3_000;
        }
        s
    }

    /// Index of `msg_id` in [`STREAMS`].
    pub fn index_of(msg_id: u32) -> Option<usize> {
        STREAMS.iter().position(|d| d.msg_id == msg_id)
    }

    /// Apply MAV_CMD_SET_MESSAGE_INTERVAL: `interval_us` -1 stops, 0 restores the default, a
    /// positive value sets it (clamped to [`MIN_INTERVAL_US`]).
    pub fn set_interval(
        &mut self,
        now_us: u64,
        msg_id: u32,
        interval_us: f32,
    ) -> Result<(), IntervalError> {
        let i = Self::index_of(msg_id).ok_or(IntervalError::UnknownMessage)?;
        if !interval_us.is_finite() || interval_us < -1.0 {
            return Err(IntervalError::BadInterval);
        }
        self.interval_us[i] = if interval_us < 0.0 {
            0
        } else if interval_us == 0.0 {
            STREAMS[i].default_interval_us
        } else {
            (interval_us.min(u32::MAX as f32) as u32).max(MIN_INTERVAL_US)
        };
        self.next_due_us[i] = now_us;
        Ok(())
    }

    /// Current interval of `msg_id` [us]: 0 when off, None when not a stream.
    pub fn interval_us(&self, msg_id: u32) -> Option<u32> {
        Self::index_of(msg_id).map(|i| self.interval_us[i])
    }

    /// Message ids due at `now_us`, in table order, written to `out`; returns how many. Each due
    /// stream is rescheduled one interval later (skipping missed slots, never bursting).
    pub fn due(&mut self, now_us: u64, out: &mut [u32; STREAMS.len()]) -> usize {
        let mut n = 0;
        for (i, def) in STREAMS.iter().enumerate() {
            let interval = self.interval_us[i] as u64;
            let due = &mut self.next_due_us[i];
            if interval == 0 || now_us < *due {
                continue;
            }
            out[n] = def.msg_id;
            n += 1;
            let behind = (now_us - *due) / interval;
            *due = due.saturating_add(behind.saturating_add(1).saturating_mul(interval));
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(s: &mut StreamScheduler, msg: u32, from_us: u64, to_us: u64, step_us: u64) -> usize {
        let mut out = [0; STREAMS.len()];
        let mut n = 0;
        let mut t = from_us;
        while t < to_us {
            let k = s.due(t, &mut out);
            n += out[..k].iter().filter(|&&m| m == msg).count();
            t += step_us;
        }
        n
    }

    #[test]
    fn test_default_rates_over_ten_seconds() {
        let mut s = StreamScheduler::new();
        assert_eq!(
            count(&mut s, id::GLOBAL_POSITION_INT, 0, 10_000_000, 1000),
            100
        );
        let mut s = StreamScheduler::new();
        assert_eq!(count(&mut s, id::BATTERY_STATUS, 0, 10_000_000, 1000), 10);
        let mut s = StreamScheduler::new();
        assert_eq!(count(&mut s, id::AUTOPILOT_VERSION, 0, 10_000_000, 1000), 0);
    }

    #[test]
    fn test_streaming_set_interval_is_honoured_and_reset() {
        let mut s = StreamScheduler::new();
        s.set_interval(0, id::ATTITUDE, 50_000.0).unwrap();
        assert_eq!(count(&mut s, id::ATTITUDE, 0, 1_000_000, 1000), 20);
        s.set_interval(1_000_000, id::ATTITUDE, -1.0).unwrap();
        assert_eq!(count(&mut s, id::ATTITUDE, 1_000_000, 2_000_000, 1000), 0);
        s.set_interval(2_000_000, id::ATTITUDE, 0.0).unwrap();
        assert_eq!(count(&mut s, id::ATTITUDE, 2_000_000, 3_000_000, 1000), 10);
        s.set_interval(0, id::ATTITUDE, 1.0).unwrap();
        assert_eq!(s.interval_us(id::ATTITUDE), Some(MIN_INTERVAL_US));
        assert_eq!(
            s.set_interval(0, 9999, 1000.0),
            Err(IntervalError::UnknownMessage)
        );
        assert_eq!(
            s.set_interval(0, id::ATTITUDE, f32::NAN),
            Err(IntervalError::BadInterval)
        );
        assert_eq!(
            s.set_interval(0, id::ATTITUDE, -5.0),
            Err(IntervalError::BadInterval)
        );
    }

    #[test]
    fn test_streaming_slow_steps_never_burst() {
        let mut s = StreamScheduler::new();
        // One step every 0.5 s: a 10 Hz stream is sent once per step, not five times.
        assert_eq!(count(&mut s, id::ATTITUDE, 500_000, 5_500_000, 500_000), 10);
    }
}
