//! Every run writes `<stamp>.tlog` (pymavlink's format, both directions, stamped with unix time at
//! boot + simulated time) and `<stamp>.csv`; a signal stops the run cleanly with both flushed.

mod host_support;

use host_support::{start, Client};
use mavlink::dialects::common as mav;
use sitl::tlog;
use std::time::{SystemTime, UNIX_EPOCH};

fn unix_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_micros() as u64
}

#[test]
fn test_tlog_has_both_directions_and_parses_with_mavlink() {
    let dir = tempfile::tempdir().unwrap();
    let before_us = unix_us();
    let sitl = start(dir.path(), &["--speedup", "10", "--duration", "4"]);
    let mut client = Client::new();
    // The client's heartbeats (resent while waiting) go into the log as inbound frames.
    assert!(client.wait_heartbeat(sitl.gcs, 1).is_some());
    let (tlog_path, csv_path) = (sitl.tlog.clone(), sitl.csv.clone());
    let done = sitl.wait();
    assert!(done.status.success(), "{done:#?}");
    assert!(
        done.line("stopped (duration reached) at t = 4.000 s")
            .is_some(),
        "{:?}",
        done.stdout
    );
    let after_us = unix_us();

    assert_eq!(tlog_path.extension().unwrap(), "tlog");
    assert_eq!(tlog_path.parent().unwrap(), dir.path().join("logs"));
    let bytes = std::fs::read(&tlog_path).unwrap();
    let records: Vec<_> = tlog::records(&bytes).collect();
    // Every byte belongs to a record: nothing half-written.
    let total: usize = records.iter().map(|r| 8 + r.frame.len()).sum();
    assert_eq!(total, bytes.len());
    let mut vehicle_heartbeats = 0;
    let mut client_heartbeats = 0;
    let first = records.first().expect("records").unix_time_us;
    let mut last = first;
    for r in &records {
        let msgs = host_support::decode_all(r.frame);
        assert_eq!(msgs.len(), 1, "record is not exactly one valid frame");
        let (h, m) = &msgs[0];
        if let mav::MavMessage::HEARTBEAT(_) = m {
            match h.system_id {
                1 => vehicle_heartbeats += 1,
                255 => client_heartbeats += 1,
                _ => {}
            }
        }
        // Simulated-time stamps never go backwards and stay inside the 4 s run.
        assert!(r.unix_time_us >= last);
        last = r.unix_time_us;
    }
    assert!(vehicle_heartbeats >= 3, "{vehicle_heartbeats}");
    assert!(client_heartbeats >= 1, "{client_heartbeats}");
    assert!(last - first <= 4_000_000);
    // Boot time is the wall clock at start: the stamps read as a real-time recording.
    assert!(
        first >= before_us && first <= after_us,
        "{first} not in [{before_us}, {after_us}]"
    );

    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "t_s",
        "z_m",
        "w1_rad_s",
        "w1_rpm",
        "arm_rad",
        "u1_n",
        "sp_z_m",
        "mode",
        "flight_mode",
        "armed",
    ] {
        assert!(header.contains(&col), "{col} missing from {header:?}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // 4 s at the default 50 rows per simulated second.
    assert_eq!(rows.len(), 200);
    let col = |row: &Vec<&str>, name: &str| {
        row[header.iter().position(|h| *h == name).unwrap()].to_string()
    };
    let last = rows.last().unwrap();
    // Floating disarmed at home the whole time.
    assert_eq!(col(last, "armed"), "0");
    assert!(!col(last, "flight_mode").is_empty());
    let z: f64 = col(last, "z_m").parse().unwrap();
    assert!((z + 0.05).abs() < 0.02, "z = {z}");
}

#[test]
fn test_sigterm_stops_cleanly_with_logs_flushed() {
    let dir = tempfile::tempdir().unwrap();
    let sitl = start(dir.path(), &["--speedup", "10"]);
    assert!(host_support::sink_heartbeat(&sitl.gcs_sink, 1).is_some());
    let (tlog_path, csv_path) = (sitl.tlog.clone(), sitl.csv.clone());
    let done = sitl.stop("TERM");
    assert!(done.status.success(), "{done:#?}");
    assert!(done.line("stopped (signal)").is_some(), "{:?}", done.stdout);
    let wrote = done.line("wrote ").unwrap();
    let frames = host_support::count_before(wrote, "frames)").unwrap();
    let bytes = std::fs::read(&tlog_path).unwrap();
    assert_eq!(tlog::records(&bytes).count() as u64, frames);
    assert!(frames > 0);
    let rows = host_support::count_before(wrote, "rows)").unwrap();
    assert_eq!(
        std::fs::read_to_string(&csv_path).unwrap().lines().count() as u64,
        rows + 1
    );
}
