//! The frame parser (`firmware_core::link::wire::Frames`) on any bytes: no panic; every item
//! consumes bytes right after the previous one and together they account for the whole datagram;
//! every frame is exactly its header, payload, CRC (and signature) bytes with a matching CRC;
//! a frame that decodes re-encodes to a frame that decodes to the same bytes again.
#![no_main]

use firmware_core::link::wire::{self, Frames, STX_V1, STX_V2};
use libfuzzer_sys::fuzz_target;
use mavlink::dialects::common::MavMessage;
use mavlink::{MavHeader, MavlinkVersion, Message};

fuzz_target!(|data: &[u8]| {
    let mut walk = Frames::new(data);
    let mut at = 0;
    while let Some(item) = walk.next() {
        let end = walk.offset();
        assert!(end > at && end <= data.len(), "no progress at {at}: {end}");
        if let Ok(f) = item {
            check_frame(&data[at..end], &f);
            if let Ok(msg) = f.parse() {
                round_trip(&f, &msg);
            }
        }
        at = end;
    }
    assert_eq!(at, data.len(), "bytes left unaccounted");
});

/// The frame's bytes against its view: start byte, length, CRC over the header and payload.
fn check_frame(bytes: &[u8], f: &wire::RawFrame<'_>) {
    let len = bytes[1] as usize;
    let (header, msgid, sig) = match (bytes[0], f.version) {
        (STX_V2, MavlinkVersion::V2) => {
            let sig = if bytes[2] & 1 != 0 { 13 } else { 0 };
            (
                10,
                u32::from_le_bytes([bytes[7], bytes[8], bytes[9], 0]),
                sig,
            )
        }
        (STX_V1, MavlinkVersion::V1) => (6, bytes[5] as u32, 0),
        (b, v) => panic!("start byte {b:#x} for {v:?}"),
    };
    assert_eq!(bytes.len(), header + len + 2 + sig, "frame length");
    assert_eq!((f.msgid, f.payload), (msgid, &bytes[header..header + len]));
    let crc = u16::from_le_bytes([bytes[header + len], bytes[header + len + 1]]);
    assert_eq!(
        crc,
        mavlink::calculate_crc(&bytes[1..header + len], MavMessage::extra_crc(msgid))
    );
}

/// A decoded message re-encodes to a MAVLink 2 frame that the parser reads back and that
/// decodes and encodes to the same bytes (NaN fields compare unequal, bytes do not).
fn round_trip(f: &wire::RawFrame<'_>, msg: &MavMessage) {
    let h = MavHeader {
        system_id: f.sysid as u32,
        component_id: f.compid,
        sequence: f.seq,
    };
    let again = wire::encode(h, msg);
    let mut frames = Frames::new(again.raw_bytes());
    let back = frames
        .next()
        .expect("one item")
        .expect("an encoded frame parses");
    assert!(frames.next().is_none(), "one frame");
    let msg2 = back.parse().expect("an encoded message decodes");
    assert_eq!(msg2.message_id(), msg.message_id());
    assert_eq!(wire::encode(h, &msg2).raw_bytes(), again.raw_bytes());
}
