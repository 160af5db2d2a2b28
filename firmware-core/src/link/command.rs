//! The command microservice's wire side: COMMAND_LONG and COMMAND_INT read into one
//! [`CommandRequest`] (whose targets it decodes into local ENU: [`CommandRequest::horizontal_enu_m`],
//! [`CommandRequest::altitude_up_m`], [`CommandRequest::yaw_enu_rad`]), and COMMAND_ACK built
//! back, including for command ids the typed dialect does not know (those must still be answered
//! MAV_RESULT_UNSUPPORTED).

// The plain and *_INT global frames are deprecated in MAVLink but still sent; they must be
// understood.
#![allow(deprecated)]

use crate::frames::{yaw_ned_to_enu, GeoOrigin};
use crate::link::text::Text;
use crate::link::wire::{self, RawFrame};
use crate::number::{self, Num};
use crate::text;
use mavlink::dialects::common::{
    MavCmd, MavFrame, MavMessage, MavResult, COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA,
};
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MessageData};

/// Who sent a message: for addressing replies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sender {
    /// Sender system id.
    pub sysid: u8,
    /// Sender component id.
    pub compid: u8,
    /// The host's peer index the datagram came from.
    pub peer: u8,
}

/// What param 7 is when the frame does not say (COMMAND_LONG, or a frame that is neither
/// GLOBAL nor GLOBAL_RELATIVE_ALT).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AltitudeRef {
    /// Above mean sea level.
    Amsl,
    /// Above home (the water surface).
    Relative,
}

/// A command from COMMAND_LONG or COMMAND_INT. NaN parameters mean "not set"; +-Inf is refused
/// ([`crate::number`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandRequest {
    /// Command id.
    pub command: MavCmd,
    /// Parameters 1-7. For COMMAND_INT, 5 and 6 hold x and y as plain numbers and 7 holds z.
    pub params: [f32; 7],
    /// COMMAND_INT's exact x, y (latitude, longitude in 1e-7 degrees for global frames).
    pub xy_int: Option<(i32, i32)>,
    /// COMMAND_INT's frame.
    pub frame: Option<MavFrame>,
    /// Sender.
    pub from: Sender,
}

impl CommandRequest {
    /// From a COMMAND_LONG.
    pub fn from_long(c: &COMMAND_LONG_DATA, from: Sender) -> Self {
        Self {
            command: c.command,
            params: [
                c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
            ],
            xy_int: None,
            frame: None,
            from,
        }
    }

    /// From a COMMAND_INT.
    pub fn from_int(c: &COMMAND_INT_DATA, from: Sender) -> Self {
        Self {
            command: c.command,
            params: [
                c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z,
            ],
            xy_int: Some((c.x, c.y)),
            frame: Some(c.frame),
            from,
        }
    }

    /// Parameter `n` (1-7), None when NaN ("not set"). +-Inf comes back as it is: the
    /// dispatcher refuses it first in every parameter a command reads ([`Self::first_infinite`]).
    pub fn param(&self, n: usize) -> Option<f32> {
        let v = *self.params.get(n.wrapping_sub(1))?;
        (!v.is_nan()).then_some(v)
    }

    /// The first of the parameters `slots` (numbers 1-7) that holds +-Inf, with its value:
    /// Inf is never a value and never "not set" ([`crate::number`]).
    pub fn first_infinite(&self, slots: &[usize]) -> Option<(usize, f32)> {
        slots.iter().find_map(|&n| {
            let v = *self.params.get(n.wrapping_sub(1))?;
            number::nan_unset(v).is_err().then_some((n, v))
        })
    }

    /// Latitude and longitude [deg] of params 5/6: None when not set (COMMAND_LONG: both NaN,
    /// or 0/0 as pymavlink scripts send; COMMAND_INT: 1e-7 degrees, 0/0 or both INT32_MAX),
    /// Err when only one of the two is set or one is infinite.
    pub fn location_deg(&self) -> Option<Result<(f64, f64), Text>> {
        let one_only = || Some(Err(Text::of("only one of latitude/longitude")));
        match self.xy_int {
            Some((x, y)) => match (x == i32::MAX, y == i32::MAX) {
                (true, true) => None,
                (true, false) | (false, true) => one_only(),
                _ if x == 0 && y == 0 => None,
                _ => Some(Ok((x as f64 * 1e-7, y as f64 * 1e-7))),
            },
            None => {
                let (lat, lon) = (self.params[4], self.params[5]);
                match (number::nan_unset(lat), number::nan_unset(lon)) {
                    (Ok(None), Ok(None)) => None,
                    (Ok(Some(lat)), Ok(Some(lon))) => {
                        if lat == 0.0 && lon == 0.0 {
                            None
                        } else {
                            Some(Ok((lat as f64, lon as f64)))
                        }
                    }
                    (Ok(_), Ok(_)) => one_only(),
                    _ => Some(Err(text!(
                        "latitude/longitude {}/{} not finite",
                        Num(lat),
                        Num(lon)
                    ))),
                }
            }
        }
    }

    /// The location of params 5/6 ([`Self::location_deg`]) as east and north of `origin` [m];
    /// None when not set, Err (saying why) when latitude or longitude is out of range.
    pub fn horizontal_enu_m(&self, origin: &GeoOrigin) -> Option<Result<[f32; 2], Text>> {
        let (lat, lon) = match self.location_deg()? {
            Ok(l) => l,
            Err(why) => return Some(Err(why)),
        };
        if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
            return Some(Err(text!(
                "latitude/longitude {}/{} invalid",
                Num(lat as f32),
                Num(lon as f32)
            )));
        }
        let p = origin.to_local_enu(lat, lon, origin.alt_amsl_m);
        Some(Ok([p[0], p[1]]))
    }

    /// Param 7 as height above the home water surface [m] (negative: depth), None when not set:
    /// AMSL in the GLOBAL frames, relative in the GLOBAL_RELATIVE_ALT ones, `otherwise` without
    /// a frame (COMMAND_LONG) or in any other frame.
    pub fn altitude_up_m(&self, origin: &GeoOrigin, otherwise: AltitudeRef) -> Option<f32> {
        let z = self.param(7)?;
        let reference = match self.frame {
            Some(MavFrame::MAV_FRAME_GLOBAL) | Some(MavFrame::MAV_FRAME_GLOBAL_INT) => {
                AltitudeRef::Amsl
            }
            Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT)
            | Some(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) => AltitudeRef::Relative,
            _ => otherwise,
        };
        Some(match reference {
            AltitudeRef::Amsl => z - origin.alt_amsl_m,
            AltitudeRef::Relative => z,
        })
    }

    /// Param `n` as a heading in the paper's convention (ENU, from east counter-clockwise)
    /// [rad]; MAVLink's is from north, clockwise [rad]. None when not set.
    pub fn yaw_enu_rad(&self, n: usize) -> Option<f32> {
        self.param(n).map(yaw_ned_to_enu)
    }

    /// The COMMAND_ACK answering this command.
    pub fn ack(&self, result: MavResult) -> MavMessage {
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: self.command,
            result,
            progress: 0,
            result_param2: 0,
            target_system: self.from.sysid,
            target_component: self.from.compid,
        })
    }
}

/// A COMMAND_LONG/COMMAND_INT frame the dialect could not parse (unknown command id or frame),
/// read from its raw bytes: both messages keep command at bytes 28-29 and targets at 30-31.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawCommand {
    /// Command id as sent.
    pub command: u16,
    /// Target system.
    pub target_system: u8,
    /// Target component.
    pub target_component: u8,
}

impl RawCommand {
    /// Read from a COMMAND_LONG (76) or COMMAND_INT (75) frame.
    pub fn from_frame(frame: &RawFrame<'_>) -> Option<Self> {
        if frame.msgid != COMMAND_LONG_DATA::ID && frame.msgid != COMMAND_INT_DATA::ID {
            return None;
        }
        Some(Self {
            command: u16::from_le_bytes([frame.byte(28), frame.byte(29)]),
            target_system: frame.byte(30),
            target_component: frame.byte(31),
        })
    }

    /// True when the id is one the dialect knows (so it was the frame field that was invalid).
    pub fn is_known(&self) -> bool {
        let mut payload = [0u8; COMMAND_LONG_DATA::ENCODED_LEN];
        payload[28..30].copy_from_slice(&self.command.to_le_bytes());
        COMMAND_LONG_DATA::deser(mavlink::MavlinkVersion::V2, &payload).is_ok()
    }
}

/// COMMAND_ACK frame for a raw command id the typed dialect cannot express.
pub fn raw_ack(
    header: MavHeader,
    command: u16,
    result: MavResult,
    to: Sender,
) -> MAVLinkV2MessageRaw {
    let id = command.to_le_bytes();
    let payload = [
        id[0],
        id[1],
        result as u8,
        0,
        0,
        0,
        0,
        0,
        to.sysid,
        to.compid,
    ];
    wire::encode_raw(
        header,
        COMMAND_ACK_DATA::ID,
        &payload,
        COMMAND_ACK_DATA::EXTRA_CRC,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::wire::Frames;
    use mavlink::Message;

    const ORIGIN: GeoOrigin = crate::frames::test_origin(2.0);
    const FROM: Sender = Sender {
        sysid: 255,
        compid: 190,
        peer: 0,
    };

    fn long(params: [f32; 7]) -> CommandRequest {
        let c = COMMAND_LONG_DATA {
            param1: params[0],
            param2: params[1],
            param3: params[2],
            param4: params[3],
            param5: params[4],
            param6: params[5],
            param7: params[6],
            command: MavCmd::MAV_CMD_DO_REPOSITION,
            ..Default::default()
        };
        CommandRequest::from_long(&c, FROM)
    }

    fn int(frame: MavFrame, x: i32, y: i32, z: f32) -> CommandRequest {
        let c = COMMAND_INT_DATA {
            param1: f32::NAN,
            param2: f32::NAN,
            param3: f32::NAN,
            param4: f32::NAN,
            x,
            y,
            z,
            command: MavCmd::MAV_CMD_DO_REPOSITION,
            frame,
            ..Default::default()
        };
        CommandRequest::from_int(&c, FROM)
    }

    #[test]
    fn test_location_decoded_east_north_of_origin() {
        let nan = f32::NAN;
        // COMMAND_LONG: degrees; NaN or 0/0 is "not set".
        assert!(long([nan; 7]).horizontal_enu_m(&ORIGIN).is_none());
        assert!(long([0.0; 7]).horizontal_enu_m(&ORIGIN).is_none());
        let at = |r: &CommandRequest| r.horizontal_enu_m(&ORIGIN).unwrap().unwrap();
        let here = long([nan, nan, nan, nan, 38.867, 121.531, nan]);
        let h = at(&here);
        // f32 degrees are good to about a metre here.
        assert!(h[0].abs() < 1.5 && h[1].abs() < 1.5, "{h:?}");
        // COMMAND_INT: 1e-7 degrees, exact; 0.00001 degree north is 1.11 m.
        let north = int(
            MavFrame::MAV_FRAME_GLOBAL_INT,
            388_670_100,
            1_215_310_000,
            nan,
        );
        let h = at(&north);
        assert!(h[0].abs() < 1e-3 && (h[1] - 1.113).abs() < 0.01, "{h:?}");
        assert!(int(MavFrame::MAV_FRAME_GLOBAL_INT, 0, 0, nan)
            .horizontal_enu_m(&ORIGIN)
            .is_none());
        let bad = int(MavFrame::MAV_FRAME_GLOBAL_INT, 950_000_000, 0, nan);
        let why = bad.horizontal_enu_m(&ORIGIN).unwrap().unwrap_err();
        assert_eq!(why.as_str(), "latitude/longitude 95/0 invalid");
    }

    #[test]
    fn test_location_one_of_two_or_infinite_is_an_error_not_unset() {
        let nan = f32::NAN;
        let lat = 38.867;
        let err = |r: &CommandRequest| r.horizontal_enu_m(&ORIGIN).unwrap().unwrap_err();
        // Only one of latitude/longitude given: ambiguous, said.
        for (a, b) in [(lat, nan), (nan, 121.5), (0.0, nan)] {
            let r = long([nan, nan, nan, nan, a, b, nan]);
            assert_eq!(err(&r).as_str(), "only one of latitude/longitude");
        }
        let r = int(MavFrame::MAV_FRAME_GLOBAL_INT, i32::MAX, 1_215_310_000, nan);
        assert_eq!(err(&r).as_str(), "only one of latitude/longitude");
        assert!(int(MavFrame::MAV_FRAME_GLOBAL_INT, i32::MAX, i32::MAX, nan)
            .horizontal_enu_m(&ORIGIN)
            .is_none());
        // Infinite is never "not set".
        let r = long([nan, nan, nan, nan, f32::INFINITY, 121.5, nan]);
        assert_eq!(err(&r).as_str(), "latitude/longitude inf/121.5 not finite");
    }

    #[test]
    fn test_inf_found_in_read_parameters_only_nan_is_unset() {
        let nan = f32::NAN;
        let r = long([1.0, f32::NEG_INFINITY, nan, f32::INFINITY, nan, nan, nan]);
        assert_eq!(r.first_infinite(&[1, 2, 4]), Some((2, f32::NEG_INFINITY)));
        assert_eq!(r.first_infinite(&[4]), Some((4, f32::INFINITY)));
        assert_eq!(r.first_infinite(&[1, 3, 5]), None);
        assert_eq!(r.first_infinite(&[0, 8]), None);
        assert_eq!(r.param(3), None);
        assert_eq!(r.param(4), Some(f32::INFINITY));
    }

    #[test]
    fn test_altitude_reference_by_frame() {
        let (amsl, rel) = (AltitudeRef::Amsl, AltitudeRef::Relative);
        let nan = f32::NAN;
        let z = |frame| int(frame, 1, 1, 5.0);
        // The frame decides where it says; 5 m AMSL with the surface at 2 m is 3 m up.
        for otherwise in [amsl, rel] {
            let global = z(MavFrame::MAV_FRAME_GLOBAL_INT);
            assert_eq!(global.altitude_up_m(&ORIGIN, otherwise), Some(3.0));
            let relative = z(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT);
            assert_eq!(relative.altitude_up_m(&ORIGIN, otherwise), Some(5.0));
        }
        // Otherwise the caller's default.
        let local = z(MavFrame::MAV_FRAME_LOCAL_NED);
        assert_eq!(local.altitude_up_m(&ORIGIN, amsl), Some(3.0));
        assert_eq!(local.altitude_up_m(&ORIGIN, rel), Some(5.0));
        let l = long([nan, nan, nan, nan, nan, nan, 5.0]);
        assert_eq!(l.altitude_up_m(&ORIGIN, amsl), Some(3.0));
        assert_eq!(l.altitude_up_m(&ORIGIN, rel), Some(5.0));
        assert_eq!(long([nan; 7]).altitude_up_m(&ORIGIN, amsl), None);
    }

    #[test]
    fn test_yaw_decoded_to_enu() {
        let nan = f32::NAN;
        let east = long([nan, nan, nan, core::f32::consts::FRAC_PI_2, nan, nan, nan]);
        assert!(east.yaw_enu_rad(4).unwrap().abs() < 1e-6);
        assert_eq!(long([nan; 7]).yaw_enu_rad(4), None);
    }

    #[test]
    fn test_raw_ack_decodes_as_command_ack_of_known_id() {
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 3,
        };
        let to = Sender {
            sysid: 255,
            compid: 190,
            peer: 0,
        };
        let raw = raw_ack(h, 400, MavResult::MAV_RESULT_UNSUPPORTED, to);
        let f = Frames::new(raw.raw_bytes()).next().unwrap().unwrap();
        let MavMessage::COMMAND_ACK(a) = f.parse().unwrap() else {
            panic!()
        };
        assert_eq!(a.command, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
        assert_eq!(a.result, MavResult::MAV_RESULT_UNSUPPORTED);
        assert_eq!((a.target_system, a.target_component), (255, 190));
        // An id the dialect lacks still makes a frame with a valid CRC.
        let raw = raw_ack(h, 65000, MavResult::MAV_RESULT_UNSUPPORTED, to);
        let f = Frames::new(raw.raw_bytes()).next().unwrap().unwrap();
        assert_eq!(u16::from_le_bytes([f.byte(0), f.byte(1)]), 65000);
        assert!(MavMessage::parse(f.version, f.msgid, f.payload).is_err());
    }
}
