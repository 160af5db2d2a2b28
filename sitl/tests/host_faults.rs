//! Issue 5 on the host side, over real UDP: SIM_* parameters set by a ground station change the
//! plant's environment (a water current makes the floating vehicle drift) and the link (a blackout
//! silences the vehicle, then it talks again); the summary counts what was lost on purpose.

mod host_support;

use host_support::{count_before, set_param, start, Client, TIMEOUT};
use std::time::{Duration, Instant};

fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn test_sim_current_moves_the_floating_vehicle() {
    let dir = tempfile::tempdir().unwrap();
    let sitl = start(dir.path(), &["--speedup", "10", "--duration", "12"]);
    let mut client = Client::new();
    assert!(client.wait_heartbeat(sitl.gcs, 1).is_some());
    // 0.5 m/s eastward current on a vehicle floating 60 % submerged.
    assert!(set_param(&mut client, sitl.gcs, "SIM_CUR_E", 0.5, false));
    let csv_path = sitl.csv.clone();
    let done = sitl.wait();
    assert!(done.status.success(), "{done:#?}");
    assert!(
        done.line("simulated faults:").is_some(),
        "{:?}",
        done.stdout
    );
    let csv = std::fs::read_to_string(csv_path).unwrap();
    let x = column(&csv, "x_m");
    let y = column(&csv, "y_m");
    // Still at home before the change reached it; drifted east (and only east) by the end.
    assert!(x[0].abs() < 1e-9);
    let east = *x.last().unwrap();
    assert!(east > 0.5, "drifted only {east} m east in 12 s");
    assert!(y.last().unwrap().abs() < 0.05 * east);
    // And SIM_* values are never persisted.
    let store = dir.path().join("params.toml");
    assert!(
        !store.exists()
            || !std::fs::read_to_string(store)
                .unwrap()
                .contains("SIM_CUR_E")
    );
}

#[test]
fn test_sim_link_blackout_silences_then_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let sitl = start(dir.path(), &["--speedup", "10"]);
    let mut client = Client::new();
    assert!(client.wait_heartbeat(sitl.gcs, 1).is_some());
    // A 2 s blackout (link time: wall-clock seconds while the loop keeps up).
    assert!(set_param(
        &mut client,
        sitl.gcs,
        "SIM_LINK_OUT_S",
        2.0,
        false
    ));
    client.send(
        sitl.gcs,
        &mavlink::dialects::common::MavMessage::PARAM_SET(
            mavlink::dialects::common::PARAM_SET_DATA {
                param_value: f32::from_bits(1),
                target_system: 1,
                target_component: 1,
                param_id: host_support::param_id("SIM_LINK_OUT"),
                param_type: mavlink::dialects::common::MavParamType::MAV_PARAM_TYPE_INT32,
            },
        ),
    );
    // Listen without sending: a silence of at least a second, then traffic again.
    let mut buf = [0u8; 2048];
    let deadline = Instant::now() + TIMEOUT;
    let mut last = Instant::now();
    let mut longest = Duration::ZERO;
    let mut resumed = false;
    while Instant::now() < deadline {
        if client.sock.recv_from(&mut buf).is_ok() {
            let gap = last.elapsed();
            longest = longest.max(gap);
            last = Instant::now();
            if longest >= Duration::from_secs(1) {
                resumed = true;
                break;
            }
        }
    }
    assert!(resumed, "no blackout seen (longest silence {longest:?})");
    let done = sitl.stop("INT");
    assert!(done.status.success(), "{done:#?}");
    let line = done.line("simulated faults:").expect("fault summary");
    assert!(count_before(line, "outbound").unwrap() > 0, "{line}");
}
