//! `sitl campaign` end to end: rows independent of jobs and shards, --rerun identical to the
//! campaign's row, Ctrl-C then --resume giving the uninterrupted file, invalid draws recorded as
//! failed runs, mission bases flown by the firmware.

mod campaign_support;

use campaign_support::*;
use std::time::{Duration, Instant};

#[test]
fn rows_are_the_same_whatever_the_jobs_and_shards() {
    let t = tempfile::tempdir().unwrap();
    let c = file(t.path(), "small.toml", SMALL);
    let (one, two) = (t.path().join("one"), t.path().join("two"));
    ok(&[s(&c), "--jobs", "1", "--out", s(&one), "--no-plots"]);
    ok(&[s(&c), "--jobs", "2", "--out", s(&two)]);
    let reference = rows(&one);
    assert_eq!(reference.lines().count(), 21);
    assert_eq!(rows(&two), reference);
    // Three shards, merged in another order.
    let shards: Vec<_> = (1..=3).map(|i| t.path().join(format!("s{i}"))).collect();
    for (i, d) in shards.iter().enumerate() {
        let shard = format!("{}/3", i + 1);
        ok(&[s(&c), "--shard", &shard, "--jobs", "1", "--out", s(d)]);
        // a shard holds exactly its runs
        let runs: Vec<u64> = rows(d)
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        assert!(runs.iter().all(|r| r % 3 == i as u64), "{runs:?}");
    }
    let merged = t.path().join("merged");
    ok(&[
        "--merge",
        s(&shards[2]),
        s(&shards[0]),
        s(&shards[1]),
        "--out",
        s(&merged),
    ]);
    assert_eq!(rows(&merged), reference);
    // The summary of the merge is the local one, wall time aside.
    let j = |d: &std::path::Path| -> serde_json::Value {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap())
                .unwrap();
        v["wall_s"] = 0.into();
        // the rerun commands name the directory
        v["worst"] = 0.into();
        v
    };
    assert_eq!(j(&merged), j(&two));
    let summary = j(&two);
    assert_eq!(summary["runs"], 20);
    assert!(summary["simulated_s"].as_f64().unwrap() > 299.0);
    // Plots of the local run and the merge.
    for d in [&two, &merged] {
        for f in [
            "hist-hold_error_m.png",
            "success-vs-plant.vehicle.mass_kg.png",
        ] {
            assert!(d.join(f).is_file(), "{} lacks {f}", d.display());
        }
        let md = std::fs::read_to_string(d.join("summary.md")).unwrap();
        assert!(
            md.contains("Wilson interval") && md.contains("| hold_error_m |"),
            "{md}"
        );
    }
    // A changed seed changes the rows; the same seed on the command line does not.
    let other = t.path().join("other");
    ok(&[s(&c), "--seed", "12", "--out", s(&other), "--no-plots"]);
    assert_ne!(rows(&other), reference);
}

#[test]
fn rerun_flies_the_campaigns_row_again_with_full_logs() {
    let t = tempfile::tempdir().unwrap();
    let c = file(t.path(), "small.toml", SMALL);
    let dir = t.path().join("c");
    ok(&[
        s(&c),
        "--runs",
        "6",
        "--out",
        s(&dir),
        "--no-plots",
        "--keep-logs",
    ]);
    let out = ok(&["--rerun", s(&dir), "--run", "4"]);
    assert!(out.contains("identical to run 4"), "{out}");
    let rerun = dir.join("rerun-4");
    let csv = std::fs::read_to_string(rerun.join("run-4.csv")).unwrap();
    assert!(csv.lines().count() > 1000, "full state CSV");
    assert!(rerun.join("run-4-path3d.png").is_file());
    // --keep-logs wrote every run's state CSV; the rerun's is the same file.
    for i in 0..6 {
        assert!(dir.join(format!("logs/run-{i:06}.csv")).is_file());
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("logs/run-000004.csv")).unwrap(),
        csv
    );
    // The rerun's row is the campaign's, cell by cell.
    let summary = std::fs::read_to_string(rerun.join("summary.txt")).unwrap();
    let row = rows(&dir)
        .lines()
        .find(|l| l.starts_with("4,"))
        .unwrap()
        .to_string();
    let cells: Vec<&str> = summary
        .lines()
        .take_while(|l| !l.starts_with("events:"))
        .map(|l| l.split_once(' ').map_or("", |(_, v)| v.trim_start()))
        .collect();
    assert_eq!(cells.join(","), row);
    // A run the campaign does not have, and a tampered row.
    assert!(refused(&["--rerun", s(&dir), "--run", "6"]).contains("runs 0..5"));
    let text = rows(&dir).replace(&row, &row.replacen("4,1,", "4,0,", 1));
    std::fs::write(dir.join("runs.csv"), text).unwrap();
    if row.starts_with("4,1,") {
        assert!(refused(&["--rerun", s(&dir), "--run", "4", "--no-plots"]).contains("differs"));
    }
}

#[test]
fn ctrl_c_keeps_the_finished_runs_and_resume_completes_them() {
    let t = tempfile::tempdir().unwrap();
    // Long enough to be interrupted: 150 water-step runs, one job.
    let c = file(
        t.path(),
        "long.toml",
        &SMALL.replace("runs = 20", "runs = 150"),
    );
    let dir = t.path().join("c");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_sitl"))
        .args([
            "campaign",
            s(&c),
            "--jobs",
            "1",
            "--out",
            s(&dir),
            "--no-plots",
        ])
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let guard = Instant::now() + Duration::from_secs(120);
    while std::fs::read_to_string(dir.join("runs.csv")).map_or(0, |t| t.lines().count()) < 4 {
        assert!(Instant::now() < guard, "no rows written");
        std::thread::sleep(Duration::from_millis(10));
    }
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let kept = rows(&dir).lines().count() - 1;
    if out.status.success() {
        // It finished before the signal arrived (a very fast machine): nothing to resume.
        assert_eq!(kept, 150);
    } else {
        assert!(
            stdout.contains("interrupted") && stdout.contains("--resume"),
            "{stdout}"
        );
        assert!((3..150).contains(&kept), "{kept} rows kept");
        // Without --resume the directory is refused rather than overwritten.
        assert!(refused(&[s(&c), "--out", s(&dir)]).contains("--resume"));
    }
    // A kill mid-write leaves half a line: resume drops it and flies that run again.
    let mut text = rows(&dir);
    text.push_str("999,1,half a ro");
    std::fs::write(dir.join("runs.csv"), text).unwrap();
    ok(&[
        s(&c),
        "--jobs",
        "2",
        "--out",
        s(&dir),
        "--resume",
        "--no-plots",
    ]);
    let reference = t.path().join("ref");
    ok(&[s(&c), "--jobs", "2", "--out", s(&reference), "--no-plots"]);
    assert_eq!(rows(&dir), rows(&reference));
    // --resume of another campaign in the same directory is refused.
    let e = refused(&[s(&c), "--seed", "3", "--out", s(&dir), "--resume"]);
    assert!(e.contains("different campaign"), "{e}");
}

#[test]
fn a_draw_the_plant_refuses_is_a_failed_run_not_a_stopped_campaign() {
    let t = tempfile::tempdir().unwrap();
    // An unbounded normal on the mass: some draws are <= 0.
    let c = file(
        t.path(),
        "wide.toml",
        "scenario = \"water-step\"\nruns = 12\nseed = 1\n[plant]\n\"vehicle.mass_kg\" = { normal = [0.3, 1.0] }\n",
    );
    let dir = t.path().join("c");
    ok(&[s(&c), "--out", s(&dir), "--no-plots"]);
    let text = rows(&dir);
    let invalid: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("invalid-draw"))
        .collect();
    assert!(!invalid.is_empty(), "{text}");
    for l in &invalid {
        let mass: f64 = l.split(',').nth(3).unwrap().parse().unwrap();
        assert!(mass <= 0.0 && l.contains("vehicle.mass_kg") && l.starts_with(char::is_numeric));
        assert_eq!(l.split(',').nth(1), Some("0"));
    }
    assert_eq!(text.lines().count(), 13);
}

#[test]
fn missions_are_flown_by_the_firmware_from_arming_to_disarming() {
    let t = tempfile::tempdir().unwrap();
    // The bundled plan, as QGroundControl saved it, plus a waypoint list of gcs-scripts' format.
    let plan = root().join("gcs-scripts/cross_surface.plan");
    let c = file(
        t.path(),
        "plan.toml",
        &format!(
            "plan = \"{}\"\nruns = 2\nseed = 3\ntime_limit_s = 120.0\n[plant]\n\
             \"vehicle.mass_kg\" = {{ uniform = [-0.01, 0.01], relative = true }}\n",
            plan.display()
        ),
    );
    let dir = t.path().join("plan");
    ok(&[s(&c), "--out", s(&dir), "--no-plots"]);
    let text = rows(&dir);
    for l in text.lines().skip(1) {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells[1], "1", "{l}");
        assert_eq!(cells[5], "2", "two crossings: {l}"); // crossings
        let z_min: f64 = cells[11].parse().unwrap();
        assert!((z_min + 2.0).abs() < 0.6, "dove to the plan's 2 m: {l}");
    }
    let out = ok(&["--rerun", s(&dir), "--run", "1", "--no-plots"]);
    assert!(
        out.contains("identical") && out.contains("Disarmed: mission complete"),
        "{out}"
    );
    // A waypoint list: an air hop; the takeoff is added, the landing sent after it completes.
    let wp = file(
        t.path(),
        "hop.txt",
        "# north, east, alt\n0, 0, 1.5\n3, 0, 1.5\n",
    );
    let c = file(
        t.path(),
        "wp.toml",
        &format!(
            "waypoints = \"{}\"\nruns = 1\nseed = 1\ntime_limit_s = 90.0\n",
            wp.display()
        ),
    );
    let dir = t.path().join("wp");
    ok(&[s(&c), "--out", s(&dir), "--no-plots"]);
    let row = rows(&dir).lines().nth(1).unwrap().to_string();
    assert!(row.starts_with("0,1,,"), "{row}");
    let out = ok(&["--rerun", s(&dir), "--run", "0", "--no-plots"]);
    assert!(out.contains("Disarmed: landed on the surface"), "{out}");
}
