//! Malformed datagrams over real UDP never crash the vehicle: garbage, truncated frames, bad CRCs,
//! oversize and empty datagrams, frames for another system. It keeps sending heartbeats, and the
//! host counts what it dropped.

mod host_support;

use firmware_core::link::wire::gcs;
use host_support::{count_before, encode, gcs_heartbeat, start, Client};
use mavlink::dialects::common as mav;

#[test]
fn test_malformed_datagrams_are_counted_and_never_crash() {
    let dir = tempfile::tempdir().unwrap();
    let mut sitl = start(dir.path(), &["--speedup", "10"]);
    let mut client = Client::new();
    assert!(client.wait_heartbeat(sitl.gcs, 1).is_some());

    let good = encode(255, 0, &gcs_heartbeat());
    let mut bad_crc = good.clone();
    let n = bad_crc.len();
    bad_crc[n - 2] ^= 0xA5;
    let truncated = good[..good.len() - 4].to_vec();
    let mut lcg: u32 = 12345;
    let mut noise = || {
        (0..300)
            .map(|_| {
                lcg = lcg.wrapping_mul(1_103_515_245).wrapping_add(12345);
                (lcg >> 16) as u8
            })
            .collect::<Vec<u8>>()
    };
    let wrong_target = encode(
        255,
        1,
        &gcs::command_long(
            mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            99,
            1,
        ),
    );
    // A header claiming 255 payload bytes with only 3 behind it; all markers; MAVLink 1 junk.
    let lying_header = vec![
        0xFD, 0xFF, 0x00, 0x00, 0x01, 0xFF, 0xBE, 0x00, 0x00, 0x00, 1, 2, 3,
    ];
    let markers = vec![0xFD; 512];
    let v1_junk = vec![0xFE, 0x09, 0x00, 0x01, 0x01, 0x00, 0xAA];
    let mut malformed = 0u64;
    for round in 0..20 {
        for bytes in [
            bad_crc.clone(),
            truncated.clone(),
            noise(),
            lying_header.clone(),
            markers.clone(),
            v1_junk.clone(),
        ] {
            client.send_raw(sitl.gcs, &bytes);
            malformed += 1;
        }
        // Valid frame and garbage in one datagram.
        let mut mixed = noise();
        mixed.extend_from_slice(&good);
        client.send_raw(sitl.gcs, &mixed);
        malformed += 1;
        client.send_raw(sitl.gcs, &[]);
        client.send_raw(sitl.gcs, &wrong_target);
        client.send_raw(sitl.sdk, &vec![0u8; 4000]); // oversize
        if round % 5 == 0 {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
    }
    // Still alive, still talking.
    assert!(sitl.alive());
    assert!(client.wait_heartbeat(sitl.gcs, 1).is_some());
    assert!(client.wait_heartbeat(sitl.gcs, 1).is_some());
    let done = sitl.stop("INT");
    assert!(done.status.success(), "{done:#?}");
    let line = done.line("link in:").expect("summary").to_string();
    assert!(
        count_before(&line, "malformed").unwrap() >= malformed,
        "{line}"
    );
    let out = done.line("link out:").unwrap();
    assert_eq!(count_before(out, "oversize"), Some(20), "{out}");
}
