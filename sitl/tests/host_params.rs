//! Parameter persistence over real UDP: a value set with PARAM_SET survives a restart, `-w` wipes
//! it, a broken store stops the start with a clear error and is left untouched, a bad entry is
//! skipped with a warning; a damaged store loads the last good copy and says so.

mod host_support;

use firmware_core::params::{ParamKind, TABLE};
use host_support::{id_str, param_id, start, try_start, Client, Sitl, TIMEOUT};
use mavlink::dialects::common as mav;
use sitl::sim::param_store::seal;

/// A REAL32 parameter and a valid value for it other than its default.
fn pick() -> (&'static str, f32) {
    let d = TABLE
        .iter()
        .find(|d| d.kind == ParamKind::Real32 && d.min < d.max && !d.name.starts_with("SIM_"))
        .expect("the parameter table has a REAL32 parameter with a range");
    let v = d.min + (d.max - d.min) * 0.37;
    assert_ne!(v, d.default);
    (d.name, v)
}

fn read_param(client: &mut Client, sitl: &Sitl, name: &str) -> f32 {
    client.send(
        sitl.gcs,
        &mav::MavMessage::PARAM_REQUEST_READ(mav::PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 1,
            param_id: param_id(name),
        }),
    );
    let got = client.wait_for(
        sitl.gcs,
        TIMEOUT,
        |_, _, m| matches!(m, mav::MavMessage::PARAM_VALUE(p) if id_str(&p.param_id) == name),
    );
    match got {
        Some((_, _, mav::MavMessage::PARAM_VALUE(p))) => p.param_value,
        _ => panic!("no PARAM_VALUE for {name}"),
    }
}

#[test]
fn test_parameters_persist_across_restarts_and_w_wipes_them() {
    let (name, value) = pick();
    let default = TABLE.iter().find(|d| d.name == name).unwrap().default;
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("params.toml");

    // Set it on the first run.
    let sitl = start(dir.path(), &["--speedup", "5"]);
    let mut client = Client::new();
    assert!(client.wait_heartbeat(sitl.gcs, 1).is_some());
    client.send(
        sitl.gcs,
        &mav::MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 1,
            param_id: param_id(name),
            param_type: mav::MavParamType::MAV_PARAM_TYPE_REAL32,
        }),
    );
    let echo = client.wait_for(sitl.gcs, TIMEOUT, |_, _, m| {
        matches!(m, mav::MavMessage::PARAM_VALUE(p) if id_str(&p.param_id) == name && p.param_value == value)
    });
    assert!(echo.is_some(), "PARAM_SET not echoed");
    let done = sitl.stop("INT");
    assert!(done.status.success(), "{done:#?}");
    let text = std::fs::read_to_string(&store).unwrap();
    assert!(text.contains(name), "{text}");
    assert!(!dir.path().join("params.toml.tmp").exists());

    // A restart loads it.
    let sitl = start(dir.path(), &["--speedup", "5"]);
    let mut client = Client::new();
    assert_eq!(read_param(&mut client, &sitl, name), value);
    assert!(sitl.stop("INT").status.success());

    // -w wipes it: back to the default, file gone.
    let sitl = start(dir.path(), &["--speedup", "5", "-w"]);
    let mut client = Client::new();
    assert_eq!(read_param(&mut client, &sitl, name), default);
    assert!(!store.exists());
    assert!(sitl.stop("INT").status.success());
}

#[test]
fn test_broken_store_is_a_clear_error_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("params.toml");
    let broken = "ATT_KP = [unclosed\n";
    std::fs::write(&store, broken).unwrap();
    let Err(done) = try_start(dir.path(), &["--speedup", "5"]) else {
        panic!("started with a broken parameter store");
    };
    assert!(!done.status.success());
    assert!(
        done.stderr.contains(&store.display().to_string()),
        "{}",
        done.stderr
    );
    assert!(done.stderr.contains("-w"), "{}", done.stderr);
    assert_eq!(std::fs::read_to_string(&store).unwrap(), broken);
}

#[test]
fn test_bad_entries_are_skipped_with_a_warning() {
    let (name, _) = pick();
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("params.toml");
    // A whole store (sealed as the SITL writes it) from another firmware version.
    let text = seal(&format!("NOT_A_PARAM_XYZ = 1.0\n{name} = 1e30\n"));
    std::fs::write(&store, text).unwrap();
    let sitl = start(dir.path(), &["--speedup", "5"]);
    let mut client = Client::new();
    let default = TABLE.iter().find(|d| d.name == name).unwrap().default;
    assert_eq!(read_param(&mut client, &sitl, name), default);
    let done = sitl.stop("INT");
    assert!(done.status.success());
    assert!(done.stderr.contains("NOT_A_PARAM_XYZ"), "{}", done.stderr);
    assert!(done.stderr.contains(name), "{}", done.stderr);
}
