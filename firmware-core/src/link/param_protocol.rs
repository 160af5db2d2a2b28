//! The MAVLink parameter microservice over the one parameter table: PARAM_REQUEST_LIST (paced
//! by the transmit queue, not burst), PARAM_REQUEST_READ by index or name, PARAM_SET with
//! validation; PX4's names of some parameters work as aliases ([`crate::params::aliases`]).
//! Values use the byte-wise encoding (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE): an INT32
//! value travels as its four bytes in the float field. Whatever a client asks for is answered at
//! once: a refused PARAM_SET with PARAM_ERROR (which MAVSDK reports as the reason) and the
//! unchanged value in PARAM_VALUE (which MAVProxy and QGroundControl read), an unknown name with
//! PARAM_ERROR.

use crate::link::text::Text;
use crate::params::{aliases, Param, ParamError, ParamKind, ParamStore, COUNT};
use crate::text;
use mavlink::dialects::common::{
    MavMessage, MavParamError, MavParamType, PARAM_ERROR_DATA, PARAM_VALUE_DATA,
};
use mavlink::types::CharArray;

/// The float field carrying `value` of a parameter of `kind` (byte-wise encoding).
pub fn encode_value(kind: ParamKind, value: f32) -> f32 {
    match kind {
        ParamKind::Real32 => value,
        ParamKind::Int32 => f32::from_bits(value as i32 as u32),
    }
}

/// The value carried by a float field sent with `param_type` (byte-wise encoding).
pub fn decode_value(param_type: MavParamType, field: f32) -> f32 {
    let bits = field.to_bits();
    match param_type {
        MavParamType::MAV_PARAM_TYPE_UINT8 => bits as u8 as f32,
        MavParamType::MAV_PARAM_TYPE_INT8 => bits as u8 as i8 as f32,
        MavParamType::MAV_PARAM_TYPE_UINT16 => bits as u16 as f32,
        MavParamType::MAV_PARAM_TYPE_INT16 => bits as u16 as i16 as f32,
        MavParamType::MAV_PARAM_TYPE_UINT32 => bits as f32,
        MavParamType::MAV_PARAM_TYPE_INT32 => bits as i32 as f32,
        _ => field,
    }
}

/// MAVLink type of a table entry.
pub fn mav_type(kind: ParamKind) -> MavParamType {
    match kind {
        ParamKind::Real32 => MavParamType::MAV_PARAM_TYPE_REAL32,
        ParamKind::Int32 => MavParamType::MAV_PARAM_TYPE_INT32,
    }
}

/// PARAM_VALUE of `p`.
pub fn param_value(store: &ParamStore, p: Param) -> MavMessage {
    param_value_as(store, p, p.name())
}

/// PARAM_VALUE of `p` under `name` (its own, or a PX4 alias of it).
pub fn param_value_as(store: &ParamStore, p: Param, name: &str) -> MavMessage {
    let def = p.def();
    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: encode_value(def.kind, store.get(p)),
        param_count: COUNT as u16,
        param_index: p.index() as u16,
        param_id: CharArray::from(name),
        param_type: mav_type(def.kind),
    })
}

/// PARAM_ERROR for the client `to` (system, component) about `name` / `index` as it asked.
pub fn param_error(name: &str, index: i16, error: MavParamError, to: (u8, u8)) -> MavMessage {
    MavMessage::PARAM_ERROR(PARAM_ERROR_DATA {
        param_index: index,
        target_system: to.0,
        target_component: to.1,
        param_id: CharArray::from(name),
        error,
    })
}

/// What a PARAM_SET did.
#[derive(Clone, Debug, PartialEq)]
pub enum SetOutcome {
    /// Stored; the parameter and the PARAM_VALUE to broadcast.
    Changed(Param, MavMessage),
    /// Refused; the PARAM_VALUE echoing the unchanged value, the error and why.
    Refused(MavMessage, MavParamError, Text),
    /// No such parameter; why.
    Unknown(Text),
}

/// Apply a PARAM_SET of `name` (a parameter or a PX4 alias) to `field` sent as `param_type`.
///
/// Integer types are decoded byte-wise; a client that put a plain float in the field of an
/// integer parameter (pymavlink's `param_set_send` with an INT32 type does) is understood too:
/// for this table's small integer ranges the two readings never both pass validation. An
/// integer parameter also takes a REAL32-typed whole number (pymavlink's default type, and
/// MAVProxy's after a `@PARAM/param.pck` download); a REAL32 parameter takes only REAL32.
pub fn handle_set(
    store: &mut ParamStore,
    name: &str,
    field: f32,
    param_type: MavParamType,
) -> SetOutcome {
    let Some((p, answer_name)) = aliases::resolve(name) else {
        return SetOutcome::Unknown(text!("PARAM_SET: no parameter {}", name));
    };
    let def = p.def();
    let refuse = |store: &ParamStore, error, why| {
        SetOutcome::Refused(param_value_as(store, p, answer_name), error, why)
    };
    if def.kind == ParamKind::Real32 && param_type != MavParamType::MAV_PARAM_TYPE_REAL32 {
        return refuse(
            store,
            MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH,
            text!(
                "{} refused: REAL32, not {}",
                answer_name,
                type_name(param_type)
            ),
        );
    }
    let decoded = decode_value(param_type, field);
    let value = if param_type != MavParamType::MAV_PARAM_TYPE_REAL32
        && !def.accepts(decoded)
        && def.accepts(field)
    {
        field
    } else {
        decoded
    };
    match store.set(p, value) {
        Ok(()) => SetOutcome::Changed(p, param_value_as(store, p, answer_name)),
        Err(e) => {
            let why = match e {
                ParamError::NotFinite => text!("{} refused: value not finite", answer_name),
                ParamError::OutOfRange if def.kind == ParamKind::Int32 => text!(
                    "{} refused: {} not a whole number in [{}, {}]",
                    answer_name,
                    value,
                    def.min,
                    def.max
                ),
                ParamError::OutOfRange => text!(
                    "{} refused: {} outside [{}, {}]",
                    answer_name,
                    value,
                    def.min,
                    def.max
                ),
            };
            refuse(
                store,
                MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
                why,
            )
        }
    }
}

/// Short name of a MAV_PARAM_TYPE, for refusals.
fn type_name(t: MavParamType) -> &'static str {
    use MavParamType as T;
    match t {
        T::MAV_PARAM_TYPE_UINT8 => "UINT8",
        T::MAV_PARAM_TYPE_INT8 => "INT8",
        T::MAV_PARAM_TYPE_UINT16 => "UINT16",
        T::MAV_PARAM_TYPE_INT16 => "INT16",
        T::MAV_PARAM_TYPE_UINT32 => "UINT32",
        T::MAV_PARAM_TYPE_INT32 => "INT32",
        T::MAV_PARAM_TYPE_UINT64 => "UINT64",
        T::MAV_PARAM_TYPE_INT64 => "INT64",
        T::MAV_PARAM_TYPE_REAL32 => "REAL32",
        T::MAV_PARAM_TYPE_REAL64 => "REAL64",
    }
}

/// The whole table as the file `@PARAM/param.pck` that MAVProxy and QGroundControl download
/// over MAVLink FTP instead of PARAM_REQUEST_LIST (ArduPilot's packed format, as MAVProxy's
/// `param_ftp` decodes it): a header (magic, count, total: u16 each, little-endian), then one
/// entry per parameter in index order: type (low nibble: 3 int32, 4 float; high nibble bit 0:
/// a default follows), `(suffix length - 1) << 4 | length of the prefix shared with the previous
/// name`, the name's suffix, the value and, with defaults asked for, the default when it differs
/// from the value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamPck {
    /// `?withdefaults=1`: carry the defaults too.
    pub with_defaults: bool,
}

/// `param.pck` magic without defaults.
pub const PCK_MAGIC: u16 = 0x671b;
/// `param.pck` magic with defaults.
pub const PCK_MAGIC_DEFAULTS: u16 = 0x671c;
/// Longest entry [bytes]: type, lengths, a 16-character name, value and default.
const PCK_ENTRY_MAX: usize = 2 + 16 + 8;

impl ParamPck {
    /// Size of the file [bytes] for the values in `store`.
    pub fn len(&self, store: &ParamStore) -> usize {
        let mut n = 6;
        self.for_each_entry(store, &mut |e| {
            n += e.len();
            true
        });
        n
    }

    /// Copy the file's bytes from `offset` into `out`; returns how many (0 at or past the end).
    pub fn read(&self, store: &ParamStore, offset: usize, out: &mut [u8]) -> usize {
        let mut copied = 0;
        let mut at = 0; // file offset of the chunk below
        let mut copy = |chunk: &[u8], copied: &mut usize| {
            let end = at + chunk.len();
            let want = offset + *copied;
            if want < end && *copied < out.len() {
                let from = want.max(at) - at;
                let n = (chunk.len() - from).min(out.len() - *copied);
                out[*copied..*copied + n].copy_from_slice(&chunk[from..from + n]);
                *copied += n;
            }
            at = end;
            *copied < out.len()
        };
        let magic = if self.with_defaults {
            PCK_MAGIC_DEFAULTS
        } else {
            PCK_MAGIC
        };
        let mut header = [0u8; 6];
        header[..2].copy_from_slice(&magic.to_le_bytes());
        header[2..4].copy_from_slice(&(COUNT as u16).to_le_bytes());
        header[4..].copy_from_slice(&(COUNT as u16).to_le_bytes());
        if copy(&header, &mut copied) {
            self.for_each_entry(store, &mut |e| copy(e, &mut copied));
        }
        copied
    }

    /// Every entry's bytes in file order, until `f` returns false.
    fn for_each_entry(&self, store: &ParamStore, f: &mut dyn FnMut(&[u8]) -> bool) {
        let mut prev: &[u8] = &[];
        for p in Param::ALL {
            let def = p.def();
            let name = def.name.as_bytes();
            let shared = name
                .iter()
                .zip(prev)
                .take_while(|(a, b)| a == b)
                .count()
                .min(name.len() - 1)
                .min(15);
            let suffix = &name[shared..];
            let value = store.get(p);
            let with_default = self.with_defaults && value != def.default;
            let mut e = [0u8; PCK_ENTRY_MAX];
            let kind = match def.kind {
                ParamKind::Int32 => 3u8,
                ParamKind::Real32 => 4u8,
            };
            e[0] = kind | if with_default { 0x10 } else { 0 };
            e[1] = (((suffix.len() - 1) as u8) << 4) | shared as u8;
            e[2..2 + suffix.len()].copy_from_slice(suffix);
            let mut n = 2 + suffix.len();
            let bytes = |v: f32| match def.kind {
                ParamKind::Int32 => (v as i32).to_le_bytes(),
                ParamKind::Real32 => v.to_le_bytes(),
            };
            e[n..n + 4].copy_from_slice(&bytes(value));
            n += 4;
            if with_default {
                e[n..n + 4].copy_from_slice(&bytes(def.default));
                n += 4;
            }
            if !f(&e[..n]) {
                return;
            }
            prev = name;
        }
    }
}

/// The PARAM_REQUEST_LIST in progress: the next index to send, if any.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ParamList {
    next: Option<usize>,
}

impl ParamList {
    /// Start (or restart) sending the whole table.
    pub fn start(&mut self) {
        self.next = Some(0);
    }

    /// True while a list is being sent.
    pub fn active(&self) -> bool {
        self.next.is_some()
    }

    /// Next PARAM_VALUE of the list.
    pub fn next(&mut self, store: &ParamStore) -> Option<MavMessage> {
        let p = Param::from_index(self.next?);
        self.next = p
            .and_then(|p| Param::from_index(p.index() + 1))
            .map(Param::index);
        p.map(|p| param_value(store, p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::String;
    use std::vec;
    use std::vec::Vec;

    fn value_of(m: &MavMessage) -> (f32, u16, u16, MavParamType) {
        match m {
            MavMessage::PARAM_VALUE(p) => {
                (p.param_value, p.param_index, p.param_count, p.param_type)
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn test_int32_round_trip_bytewise() {
        let mut store = ParamStore::new();
        let field = f32::from_bits(3);
        let out = handle_set(
            &mut store,
            "FS_LINK_ACT",
            field,
            MavParamType::MAV_PARAM_TYPE_INT32,
        );
        let SetOutcome::Changed(p, m) = out else {
            panic!("{out:?}")
        };
        let (v, index, count, ty) = value_of(&m);
        assert_eq!(p, Param::FS_LINK_ACT);
        assert_eq!(v.to_bits(), 3);
        assert_eq!(ty, MavParamType::MAV_PARAM_TYPE_INT32);
        assert_eq!(count as usize, COUNT);
        assert_eq!(index as usize, Param::FS_LINK_ACT.index());
        assert_eq!(store.get(Param::FS_LINK_ACT), 3.0);
    }

    #[test]
    fn test_int32_sent_as_plain_float_is_understood() {
        let mut store = ParamStore::new();
        let out = handle_set(
            &mut store,
            "FS_LINK_ACT",
            1.0,
            MavParamType::MAV_PARAM_TYPE_INT32,
        );
        assert!(matches!(out, SetOutcome::Changed(..)), "{out:?}");
        assert_eq!(store.get(Param::FS_LINK_ACT), 1.0);
        let out = handle_set(
            &mut store,
            "FS_LINK_ACT",
            0.0,
            MavParamType::MAV_PARAM_TYPE_REAL32,
        );
        assert!(matches!(out, SetOutcome::Changed(..)), "{out:?}");
        assert_eq!(store.get(Param::FS_LINK_ACT), 0.0);
    }

    #[test]
    fn test_refused_values_echo_the_old_value() {
        let mut store = ParamStore::new();
        for bad in [f32::NAN, f32::INFINITY, 1.0e9, -3.0] {
            let out = handle_set(
                &mut store,
                "MIS_MAX_DEPTH",
                bad,
                MavParamType::MAV_PARAM_TYPE_REAL32,
            );
            let SetOutcome::Refused(m, err, why) = out else {
                panic!("{bad}: {out:?}")
            };
            assert_eq!(value_of(&m).0, 10.0);
            assert_eq!(err, MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE);
            assert!(why.as_str().starts_with("MIS_MAX_DEPTH refused"), "{why:?}");
        }
        assert_eq!(store.get(Param::MIS_MAX_DEPTH), 10.0);
        let out = handle_set(&mut store, "NOPE", 1.0, MavParamType::MAV_PARAM_TYPE_REAL32);
        assert!(matches!(out, SetOutcome::Unknown(_)));
    }

    #[test]
    fn test_integer_type_for_a_real32_parameter_is_a_type_mismatch() {
        // MAVSDK's set_param_int on a float parameter sends INT32.
        let mut store = ParamStore::new();
        let out = handle_set(
            &mut store,
            "NAV_RTL_ALT",
            f32::from_bits(7),
            MavParamType::MAV_PARAM_TYPE_INT32,
        );
        let SetOutcome::Refused(m, err, why) = out else {
            panic!("{out:?}")
        };
        assert_eq!(err, MavParamError::MAV_PARAM_ERROR_TYPE_MISMATCH);
        assert_eq!(value_of(&m).0, 5.0);
        assert_eq!(why.as_str(), "NAV_RTL_ALT refused: REAL32, not INT32");
        assert_eq!(store.get(Param::NAV_RTL_ALT), 5.0);
    }

    #[test]
    fn test_px4_alias_sets_its_target_and_answers_under_its_own_name() {
        let mut store = ParamStore::new();
        let out = handle_set(
            &mut store,
            "RTL_RETURN_ALT",
            12.0,
            MavParamType::MAV_PARAM_TYPE_REAL32,
        );
        let SetOutcome::Changed(p, MavMessage::PARAM_VALUE(v)) = out else {
            panic!("{out:?}")
        };
        assert_eq!(p, Param::NAV_RTL_ALT);
        assert_eq!(store.get(Param::NAV_RTL_ALT), 12.0);
        assert_eq!(v.param_id.to_str(), Ok("RTL_RETURN_ALT"));
        assert_eq!(v.param_type, MavParamType::MAV_PARAM_TYPE_REAL32);
        assert_eq!(v.param_value, 12.0);
        assert_eq!(v.param_index as usize, Param::NAV_RTL_ALT.index());
        // Out of the target's range: refused under the alias name.
        let out = handle_set(
            &mut store,
            "RTL_RETURN_ALT",
            500.0,
            MavParamType::MAV_PARAM_TYPE_REAL32,
        );
        let SetOutcome::Refused(MavMessage::PARAM_VALUE(v), _, why) = out else {
            panic!("{out:?}")
        };
        assert_eq!(
            (v.param_id.to_str(), v.param_value),
            (Ok("RTL_RETURN_ALT"), 12.0)
        );
        assert!(
            why.as_str().starts_with("RTL_RETURN_ALT refused"),
            "{why:?}"
        );
    }

    /// MAVProxy's `param_ftp.ftp_param_decode`, in Rust: (name, value as f64, type) per entry,
    /// and the defaults.
    fn decode_pck(data: &[u8]) -> (Vec<(String, f64, u8)>, Vec<f64>) {
        let magic = u16::from_le_bytes([data[0], data[1]]);
        let total = u16::from_le_bytes([data[4], data[5]]) as usize;
        let with_defaults = magic == PCK_MAGIC_DEFAULTS;
        assert!(with_defaults || magic == PCK_MAGIC);
        let mut d = &data[6..];
        let (mut params, mut defaults) = (Vec::new(), Vec::new());
        let mut last = Vec::new();
        while !d.is_empty() {
            let (ptype, plen) = (d[0] & 0x0F, d[1]);
            let has_default = with_defaults && d[0] & 0x10 != 0;
            let name_len = ((plen >> 4) & 0x0F) as usize + 1;
            let common = (plen & 0x0F) as usize;
            let mut name = last[..common].to_vec();
            name.extend_from_slice(&d[2..2 + name_len]);
            let v = &d[2 + name_len..];
            let num = |b: &[u8]| match ptype {
                3 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                4 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                t => panic!("type {t}"),
            };
            let value = num(v);
            defaults.push(if has_default { num(&v[4..]) } else { value });
            params.push((String::from_utf8(name.clone()).unwrap(), value, ptype));
            d = &d[2 + name_len + 4 + if has_default { 4 } else { 0 }..];
            last = name;
        }
        assert_eq!(params.len(), total);
        (params, defaults)
    }

    #[test]
    fn test_param_pck_decodes_as_mavproxy_does_to_every_parameter() {
        // GIVEN a store with one REAL32 and one INT32 value changed
        let mut store = ParamStore::new();
        store.set(Param::NAV_RTL_ALT, 12.5).unwrap();
        store.set(Param::FS_LINK_ACT, 3.0).unwrap();
        for with_defaults in [false, true] {
            let pck = ParamPck { with_defaults };
            let len = pck.len(&store);
            // WHEN the file is read whole, and in 239-byte reads as FTP does
            let mut whole = vec![0u8; len + 10];
            assert_eq!(pck.read(&store, 0, &mut whole), len);
            whole.truncate(len);
            let mut pieces = Vec::new();
            let mut buf = [0u8; 239];
            loop {
                let n = pck.read(&store, pieces.len(), &mut buf);
                if n == 0 {
                    break;
                }
                pieces.extend_from_slice(&buf[..n]);
            }
            assert_eq!(pieces, whole);
            // THEN it decodes to every parameter, in index order, with its value and type
            let (params, defaults) = decode_pck(&whole);
            assert_eq!(params.len(), COUNT);
            for (i, (name, value, ptype)) in params.iter().enumerate() {
                let p = Param::from_index(i).unwrap();
                assert_eq!(name, p.name());
                assert_eq!(*value, store.get(p) as f64, "{name}");
                assert_eq!(
                    *ptype,
                    if p.def().kind == ParamKind::Int32 {
                        3
                    } else {
                        4
                    }
                );
                if with_defaults {
                    assert_eq!(defaults[i], p.default_value() as f64, "{name}");
                }
            }
        }
        assert_eq!(
            ParamPck {
                with_defaults: false
            }
            .read(&store, 100_000, &mut buf_of(8)),
            0
        );
    }

    fn buf_of(n: usize) -> Vec<u8> {
        vec![0; n]
    }

    #[test]
    fn test_list_walks_every_index_once() {
        let store = ParamStore::new();
        let mut list = ParamList::default();
        assert!(list.next(&store).is_none());
        list.start();
        let mut seen = 0;
        while let Some(m) = list.next(&store) {
            assert_eq!(value_of(&m).1 as usize, seen);
            seen += 1;
        }
        assert_eq!(seen, COUNT);
        assert!(!list.active());
    }
}
