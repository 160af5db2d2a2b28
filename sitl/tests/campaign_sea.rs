//! Issue 17: a campaign in a sea. Each run its own JONSWAP sea from (seed, run), the drawn Hs, Tp
//! and direction in runs.csv, and `--rerun` of a run logging the sea it flew (CI: 3 runs).

mod campaign_support;

use campaign_support::*;

#[test]
fn test_sea_state_campaign_draws_a_sea_per_run_and_logs_it() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("ss2");
    ok(&[
        "params/campaigns/cross-medium-sea-state-2.toml",
        "--overlay",
        "params/overlays/sea-state-2.toml",
        "--runs",
        "3",
        "--jobs",
        "2",
        "--out",
        s(&out),
        "--no-plots",
    ]);
    let text = rows(&out);
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (hs, tp, dir) = (
        col("plant.surface.hs_m"),
        col("plant.surface.tp_s"),
        col("plant.surface.direction_deg"),
    );
    let drawn: Vec<[f64; 3]> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            [hs, tp, dir].map(|i| f[i].parse().unwrap())
        })
        .collect();
    assert_eq!(drawn.len(), 3);
    for d in &drawn {
        assert!(
            (0.1..=0.5).contains(&d[0]) && (2.0..=3.5).contains(&d[1]),
            "{d:?}"
        );
        assert!((0.0..=360.0).contains(&d[2]), "{d:?}");
    }
    assert!(drawn[0] != drawn[1] && drawn[1] != drawn[2]);
    // --rerun of run 1: its state CSV carries the sea at the vehicle
    let rerun = t.path().join("rerun");
    ok(&[
        "--rerun",
        s(&out),
        "--run",
        "1",
        "--out",
        s(&rerun),
        "--no-plots",
    ]);
    let csv = std::fs::read_dir(&rerun)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "csv"))
        .expect("the rerun's state CSV");
    let head = std::fs::read_to_string(csv).unwrap();
    assert!(
        head.lines().next().unwrap().ends_with("eta_m,clear_m,ks_v"),
        "{}",
        head.lines().next().unwrap()
    );
}
