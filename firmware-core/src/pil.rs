//! The processor-in-the-loop exchange between the SITL host and the firmware image running in an
//! emulator (or on a board): framed, checksummed, versioned, shared by both ends so they cannot
//! disagree on the layout. See docs/pil.md.
//!
//! A frame is `magic "PL" | version | kind | seq u32 | len u16 | payload | crc32 u32`, little
//! endian; the CRC-32 (IEEE) covers everything before it. Each direction numbers its frames from
//! 0, so a lost, repeated or reordered frame is a sequence error, never a silent desync. Payloads
//! are at most [`MAX_PAYLOAD`] bytes: a MAVLink frame (280) plus a little, so either end needs
//! only one frame buffer. Floats travel as their bits: the two builds compare bit for bit.

use crate::feedback::{Actuators, Feedback};
use crate::flight::Setpoint;
use crate::sensors::Sensors;

/// The two bytes every frame starts with.
pub const MAGIC: [u8; 2] = *b"PL";
/// Version of the exchange; a host and an image of different versions refuse each other.
pub const VERSION: u8 = 2;
/// Header bytes before the payload.
pub const HEADER_LEN: usize = 10;
/// Largest payload.
pub const MAX_PAYLOAD: usize = 320;
/// Largest frame on the wire.
pub const MAX_FRAME: usize = HEADER_LEN + MAX_PAYLOAD + 4;

/// What a frame carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// image -> host, once at reset: version, RAM figures.
    Hello = 0x81,
    /// host -> image: what to run (autopilot or flight controller) and the boot configuration.
    Boot = 0x01,
    /// host -> image: one parameter (index, value), before [`Kind::Start`].
    Param = 0x02,
    /// host -> image: a signing record to restore, before [`Kind::Start`].
    Signing = 0x03,
    /// host -> image: configuration done; the image answers [`Kind::Ready`].
    Start = 0x04,
    /// image -> host: configured.
    Ready = 0x84,
    /// host -> image: one received MAVLink datagram (peer, bytes), before its step.
    Datagram = 0x05,
    /// host -> image: one control step (times, feedback, the scenario's setpoint).
    Step = 0x06,
    /// image -> host: one outgoing MAVLink frame of the step, before [`Kind::StepDone`].
    TxFrame = 0x82,
    /// image -> host: the step's actuator commands and its cost.
    StepDone = 0x83,
    /// host -> image: finish; the image answers [`Kind::Report`] and exits.
    End = 0x07,
    /// image -> host: the run's budget figures.
    Report = 0x85,
    /// image -> host: the image refuses a frame (text) and stops.
    Error = 0x8F,
}

impl Kind {
    /// The kind of byte `b`.
    pub fn from_u8(b: u8) -> Option<Self> {
        use Kind::*;
        [
            Hello, Boot, Param, Signing, Start, Ready, Datagram, Step, TxFrame, StepDone, End,
            Report, Error,
        ]
        .into_iter()
        .find(|k| *k as u8 == b)
    }
}

/// Why a frame was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// Not "PL" where a frame starts.
    BadMagic,
    /// Another version of the exchange.
    Version(u8),
    /// An unknown kind byte.
    UnknownKind(u8),
    /// Payload longer than [`MAX_PAYLOAD`].
    TooLong(u16),
    /// The CRC does not match: the bytes were corrupted.
    Crc,
    /// Not the frame number expected: lost, repeated or reordered.
    Sequence {
        /// Expected.
        expected: u32,
        /// Received.
        got: u32,
    },
    /// The payload is too short for its kind.
    Short,
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FrameError::BadMagic => write!(f, "bad magic (not a PIL frame)"),
            FrameError::Version(v) => write!(f, "version {v}, expected {VERSION}"),
            FrameError::UnknownKind(k) => write!(f, "unknown kind 0x{k:02x}"),
            FrameError::TooLong(n) => write!(f, "payload of {n} bytes (at most {MAX_PAYLOAD})"),
            FrameError::Crc => write!(f, "CRC mismatch (corrupted frame)"),
            FrameError::Sequence { expected, got } => {
                write!(
                    f,
                    "frame {got} where {expected} was due (lost or out of order)"
                )
            }
            FrameError::Short => write!(f, "payload too short for its kind"),
        }
    }
}

/// CRC-32 (IEEE 802.3, reflected, as zlib's), bitwise: small code, and the frames are short.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Write a frame of `kind` number `seq` with `payload` into `out`; returns its length.
/// `payload` must be at most [`MAX_PAYLOAD`] bytes and `out` at least [`MAX_FRAME`].
pub fn encode(kind: Kind, seq: u32, payload: &[u8], out: &mut [u8]) -> usize {
    let n = payload.len().min(MAX_PAYLOAD);
    out[..2].copy_from_slice(&MAGIC);
    out[2] = VERSION;
    out[3] = kind as u8;
    out[4..8].copy_from_slice(&seq.to_le_bytes());
    out[8..10].copy_from_slice(&(n as u16).to_le_bytes());
    out[HEADER_LEN..HEADER_LEN + n].copy_from_slice(&payload[..n]);
    let end = HEADER_LEN + n;
    let crc = crc32(&out[..end]);
    out[end..end + 4].copy_from_slice(&crc.to_le_bytes());
    end + 4
}

/// The header's checks: magic, version, kind, length; returns the kind, seq and payload length.
pub fn parse_header(h: &[u8; HEADER_LEN]) -> Result<(Kind, u32, usize), FrameError> {
    if h[..2] != MAGIC {
        return Err(FrameError::BadMagic);
    }
    if h[2] != VERSION {
        return Err(FrameError::Version(h[2]));
    }
    let kind = Kind::from_u8(h[3]).ok_or(FrameError::UnknownKind(h[3]))?;
    let seq = u32::from_le_bytes([h[4], h[5], h[6], h[7]]);
    let len = u16::from_le_bytes([h[8], h[9]]);
    if len as usize > MAX_PAYLOAD {
        return Err(FrameError::TooLong(len));
    }
    Ok((kind, seq, len as usize))
}

/// The CRC check of a whole frame `f` (header, payload, CRC).
pub fn check_crc(f: &[u8]) -> Result<(), FrameError> {
    let Some(end) = f.len().checked_sub(4) else {
        return Err(FrameError::Short);
    };
    let got = u32::from_le_bytes([f[end], f[end + 1], f[end + 2], f[end + 3]]);
    if crc32(&f[..end]) == got {
        Ok(())
    } else {
        Err(FrameError::Crc)
    }
}

/// A little-endian writer into a payload buffer.
pub struct Writer<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl<'a> Writer<'a> {
    /// Empty, over `buf`.
    pub fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, len: 0 }
    }
    /// Bytes written.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Nothing written yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// The bytes written.
    pub fn bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }
    /// Append raw bytes (cut at the buffer's end).
    pub fn put(&mut self, b: &[u8]) {
        let n = b.len().min(self.buf.len() - self.len);
        self.buf[self.len..self.len + n].copy_from_slice(&b[..n]);
        self.len += n;
    }
    /// Append a byte.
    pub fn u8(&mut self, v: u8) {
        self.put(&[v]);
    }
    /// Append a u16.
    pub fn u16(&mut self, v: u16) {
        self.put(&v.to_le_bytes());
    }
    /// Append a u32.
    pub fn u32(&mut self, v: u32) {
        self.put(&v.to_le_bytes());
    }
    /// Append a u64.
    pub fn u64(&mut self, v: u64) {
        self.put(&v.to_le_bytes());
    }
    /// Append an f32's bits.
    pub fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    /// Append an f64's bits.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// Append floats.
    pub fn f32s(&mut self, v: &[f32]) {
        for x in v {
            self.f32(*x);
        }
    }
}

/// A little-endian reader of a payload; reading past the end is [`FrameError::Short`].
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// At the start of `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, at: 0 }
    }
    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], FrameError> {
        let b = self
            .buf
            .get(self.at..self.at + n)
            .ok_or(FrameError::Short)?;
        self.at += n;
        Ok(b)
    }
    /// The bytes not read yet.
    pub fn rest(&mut self) -> &'a [u8] {
        let b = &self.buf[self.at.min(self.buf.len())..];
        self.at = self.buf.len();
        b
    }
    /// A byte.
    pub fn u8(&mut self) -> Result<u8, FrameError> {
        Ok(self.take(1)?[0])
    }
    /// A u16.
    pub fn u16(&mut self) -> Result<u16, FrameError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    /// A u32.
    pub fn u32(&mut self) -> Result<u32, FrameError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// A u64.
    pub fn u64(&mut self) -> Result<u64, FrameError> {
        let lo = self.u32()?;
        let hi = self.u32()?;
        Ok(u64::from(lo) | (u64::from(hi) << 32))
    }
    /// An f32 from its bits.
    pub fn f32(&mut self) -> Result<f32, FrameError> {
        Ok(f32::from_bits(self.u32()?))
    }
    /// An f64 from its bits.
    pub fn f64(&mut self) -> Result<f64, FrameError> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// `N` floats.
    pub fn f32s<const N: usize>(&mut self) -> Result<[f32; N], FrameError> {
        let mut v = [0.0; N];
        for x in &mut v {
            *x = self.f32()?;
        }
        Ok(v)
    }
}

/// What the image runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The whole autopilot (`sitl run --pil`): datagrams in, frames out.
    Autopilot,
    /// The flight controller alone on a scenario's setpoints (`sitl scenario --pil`).
    FlightController,
}

/// Append `fb` (every field: a field added to [`Feedback`] must be added here, the pattern
/// says so at build time).
pub fn put_feedback(w: &mut Writer<'_>, fb: &Feedback) {
    let Feedback {
        position_enu_m,
        velocity_enu_m_s,
        attitude_q,
        euler_rad,
        rates_body_rad_s,
        rotor_omega_rad_s,
        arm_angle_rad,
        surface_height_m,
    } = fb;
    w.f32s(position_enu_m);
    w.f32s(velocity_enu_m_s);
    w.f32s(attitude_q);
    w.f32s(euler_rad);
    w.f32s(rates_body_rad_s);
    w.f32s(rotor_omega_rad_s);
    w.f32(*arm_angle_rad);
    w.f32(*surface_height_m);
}

/// Read what [`put_feedback`] wrote.
pub fn get_feedback(r: &mut Reader<'_>) -> Result<Feedback, FrameError> {
    Ok(Feedback {
        position_enu_m: r.f32s()?,
        velocity_enu_m_s: r.f32s()?,
        attitude_q: r.f32s()?,
        euler_rad: r.f32s()?,
        rates_body_rad_s: r.f32s()?,
        rotor_omega_rad_s: r.f32s()?,
        arm_angle_rad: r.f32()?,
        surface_height_m: r.f32()?,
    })
}

/// Append `s` (every field, as [`put_feedback`]).
pub fn put_sensors(w: &mut Writer<'_>, s: &Sensors) {
    let Sensors {
        specific_force_body_m_s2,
        gps_fix,
    } = s;
    w.f32s(specific_force_body_m_s2);
    w.u8(u8::from(*gps_fix));
}

/// Read what [`put_sensors`] wrote.
pub fn get_sensors(r: &mut Reader<'_>) -> Result<Sensors, FrameError> {
    Ok(Sensors {
        specific_force_body_m_s2: r.f32s()?,
        gps_fix: r.u8()? != 0,
    })
}

/// Append a setpoint.
pub fn put_setpoint(w: &mut Writer<'_>, sp: &Setpoint) {
    w.f32s(&sp.position_enu_m);
    w.f32s(&sp.velocity_enu_m_s);
    w.f32(sp.yaw_rad);
}

/// Read a setpoint.
pub fn get_setpoint(r: &mut Reader<'_>) -> Result<Setpoint, FrameError> {
    Ok(Setpoint {
        position_enu_m: r.f32s()?,
        velocity_enu_m_s: r.f32s()?,
        yaw_rad: r.f32()?,
    })
}

/// Append actuator commands.
pub fn put_actuators(w: &mut Writer<'_>, a: &Actuators) {
    w.f32s(&a.rotor_omega_cmd_rad_s);
    w.f32(a.arm_angle_cmd_rad);
}

/// Read actuator commands.
pub fn get_actuators(r: &mut Reader<'_>) -> Result<Actuators, FrameError> {
    Ok(Actuators {
        rotor_omega_cmd_rad_s: r.f32s()?,
        arm_angle_cmd_rad: r.f32()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_crc32_is_zlibs() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn test_frame_round_trip_and_corruption_is_caught() {
        let mut out = [0u8; MAX_FRAME];
        let n = encode(Kind::Step, 7, b"hello", &mut out);
        let mut h = [0u8; HEADER_LEN];
        h.copy_from_slice(&out[..HEADER_LEN]);
        assert_eq!(parse_header(&h), Ok((Kind::Step, 7, 5)));
        assert_eq!(check_crc(&out[..n]), Ok(()));
        out[12] ^= 1;
        assert_eq!(check_crc(&out[..n]), Err(FrameError::Crc));
        h[2] = 9;
        assert_eq!(parse_header(&h), Err(FrameError::Version(9)));
    }

    #[test]
    fn test_feedback_round_trip_is_bit_exact() {
        let mut fb = Feedback::at_rest();
        fb.position_enu_m = [1.5, -0.0, f32::MIN_POSITIVE / 4.0];
        fb.arm_angle_rad = core::f32::consts::PI;
        let mut buf = [0u8; 128];
        let mut w = Writer::new(&mut buf);
        put_feedback(&mut w, &fb);
        let n = w.len();
        let back = get_feedback(&mut Reader::new(&buf[..n])).unwrap();
        assert_eq!(
            back.position_enu_m.map(f32::to_bits),
            fb.position_enu_m.map(f32::to_bits)
        );
        assert_eq!(back, fb);
    }
}
