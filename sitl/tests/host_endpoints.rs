//! `sitl run`'s UDP endpoints over real sockets: PX4 SITL's convention (send to the default
//! remotes from the vehicle's own bound ports, answer every peer that sends), several clients at
//! once, `--instance` shifting ports and system id.

mod host_support;

use host_support::{sink_heartbeat, start, Client, Sitl};

#[test]
fn test_default_remotes_hear_heartbeats_from_the_bound_ports() {
    let dir = tempfile::tempdir().unwrap();
    let sitl = start(dir.path(), &["--speedup", "10"]);
    // The stand-ins for QGroundControl (14550) and MAVSDK (14540) never sent anything.
    assert_eq!(sink_heartbeat(&sitl.gcs_sink, 1), Some(sitl.gcs));
    assert_eq!(sink_heartbeat(&sitl.sdk_sink, 1), Some(sitl.sdk));
    let done = sitl.stop("INT");
    assert!(done.status.success(), "{done:#?}");
}

#[test]
fn test_peer_from_an_ephemeral_port_is_answered() {
    let dir = tempfile::tempdir().unwrap();
    let sitl = start(dir.path(), &["--speedup", "10"]);
    let mut client = Client::new();
    // pymavlink's udpout:127.0.0.1:<gcs port>: sends first, from a port the vehicle never knew.
    let from = client.wait_heartbeat(sitl.gcs, 1);
    assert_eq!(from, Some(Sitl::target(sitl.gcs)));
    let mut sdk_client = Client::new();
    assert_eq!(
        sdk_client.wait_heartbeat(sitl.sdk, 1),
        Some(Sitl::target(sitl.sdk))
    );
    let done = sitl.stop("INT");
    assert!(done.status.success(), "{done:#?}");
}

#[test]
fn test_several_clients_at_once_all_receive_heartbeats() {
    let dir = tempfile::tempdir().unwrap();
    let sitl = start(dir.path(), &["--speedup", "10"]);
    let mut a = Client::new();
    let mut b = Client::new();
    let mut c = Client::new();
    // Two on the ground-station endpoint, one on the SDK endpoint: a peer table, not "last
    // sender wins".
    a.heartbeat(sitl.gcs);
    b.heartbeat(sitl.gcs);
    c.heartbeat(sitl.sdk);
    assert!(a.wait_heartbeat(sitl.gcs, 1).is_some());
    assert!(b.wait_heartbeat(sitl.gcs, 1).is_some());
    assert!(c.wait_heartbeat(sitl.sdk, 1).is_some());
    // After all three have spoken, each still hears the vehicle (a's turn again last).
    assert!(a.wait_heartbeat(sitl.gcs, 1).is_some());
    // The default remotes keep hearing it too.
    assert!(sink_heartbeat(&sitl.gcs_sink, 1).is_some());
    let done = sitl.stop("INT");
    assert!(done.status.success(), "{done:#?}");
    let out = done.line("link out:").unwrap();
    // 2 default remotes + 3 clients.
    assert_eq!(host_support::count_before(out, "peers"), Some(5), "{out}");
}

#[test]
fn test_instance_shifts_ports_and_system_id() {
    // Instance 37: binds 18570+37 and 14580+37, system id 38 (ports chosen to stay clear of a
    // developer's instance-0 SITL and QGroundControl).
    let dir = tempfile::tempdir().unwrap();
    let sitl = start(dir.path(), &["--speedup", "10", "--instance", "37"]);
    assert_eq!(sitl.gcs.port(), 18607);
    assert_eq!(sitl.sdk.port(), 14617);
    let mut client = Client::new();
    let from = client.wait_for(sitl.gcs, host_support::TIMEOUT, |_, h, m| {
        matches!(m, mavlink::dialects::common::MavMessage::HEARTBEAT(_))
            && h.component_id == 1
            && h.system_id != 255
    });
    let (from, header, _) = from.expect("a heartbeat");
    assert_eq!(from.port(), 18607);
    assert_eq!(header.system_id, 38);
    let done = sitl.stop("INT");
    assert!(done.status.success(), "{done:#?}");
    assert!(
        done.line("vehicle sysid 38 compid 1").is_some(),
        "{:?}",
        done.stdout
    );
}
