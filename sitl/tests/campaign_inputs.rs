//! Bad campaign input is refused before any run, naming the file and the key, and nothing in an
//! existing directory is lost.

mod campaign_support;

use campaign_support::*;

const HEAD: &str = "scenario = \"water-step\"\nruns = 4\nseed = 1\n";

#[test]
fn every_bad_input_is_refused_before_any_run() {
    let t = tempfile::tempdir().unwrap();
    for (i, (body, why)) in [
        (
            "[plant]\n\"vehicle.mas_kg\" = 1.2\n",
            "[plant] \"vehicle.mas_kg\": no such key",
        ),
        (
            "[params]\n\"SMC_NOPE\" = 1.0\n",
            "[params] \"SMC_NOPE\": no such firmware parameter",
        ),
        (
            "[plant]\n\"vehicle.mass_kg\" = { normal = [1.2, -0.1] }\n",
            "sd = -0.1 < 0",
        ),
        (
            "[plant]\n\"vehicle.mass_kg\" = { uniform = [1.3, 1.1] }\n",
            "lo = 1.3 > hi = 1.1",
        ),
        (
            "[plant]\n\"medium.rho_water_kg_m3\" = { choice = [] }\n",
            "choice is empty",
        ),
        (
            "[plant]\n\"vehicle.mass_kg\" = { uniform = [0.0, 1.2] }\n",
            "can draw 0, which is refused: vehicle.mass_kg = 0 must be finite and > 0",
        ),
        (
            "[params]\n\"SMC_WZ_LAM\" = { choice = [4.0, 500.0] }\n",
            "can draw 500",
        ),
        (
            "[plant]\n\"vehicle.mass_kg\" = { lognormal = [0.0, 1.0] }\n",
            "unknown field `lognormal`",
        ),
        (
            "[start]\nposition_enu_m = [0.0, 0.0, { uniform = [0.0, 1.0] }]\n",
            "starts floating",
        ),
        ("scenario_typo = 1\n", "invalid campaign"),
    ]
    .iter()
    .enumerate()
    {
        let c = file(t.path(), &format!("bad{i}.toml"), &format!("{HEAD}{body}"));
        let out = t.path().join(format!("out{i}"));
        let e = refused(&[s(&c), "--out", s(&out)]);
        assert!(
            e.contains(&format!("bad{i}.toml")) && e.contains(why),
            "{body}: {e}"
        );
        assert!(!out.join("runs.csv").exists(), "nothing flown for {body}");
    }
    let c = file(t.path(), "ok.toml", HEAD);
    for (args, why) in [
        (vec!["--shard", "0/2"], "1 <= I <= N"),
        (vec!["--shard", "3/2"], "1 <= I <= N"),
        (vec!["--jobs", "0"], "--jobs"),
        (vec!["--runs", "0"], "0 runs: give 1 to 10000000"),
        (vec!["--runs", "-5"], "-5 runs: give 1 to 10000000"),
    ] {
        let mut a = vec![s(&c), "--out", "/nonexistent/never"];
        a.extend(args.iter());
        assert!(refused(&a).contains(why), "{args:?}");
    }
    assert!(refused(&[s(&c)]).contains("--out"));
    assert!(refused(&["--rerun", s(t.path())]).contains("--run"));
    assert!(refused(&["--rerun", s(t.path()), "--run", "0"]).contains("campaign.json"));
    let missing = file(
        t.path(),
        "missing.toml",
        "plan = \"nowhere.plan\"\nruns = 1\nseed = 1\n",
    );
    assert!(refused(&[s(&missing), "--out", "/nonexistent/x"]).contains("nowhere.plan"));
}

#[test]
fn a_finished_campaign_is_never_overwritten_and_shards_must_match() {
    let t = tempfile::tempdir().unwrap();
    let c = file(t.path(), "ok.toml", HEAD);
    let dir = t.path().join("c");
    ok(&[s(&c), "--out", s(&dir), "--no-plots"]);
    let before = rows(&dir);
    assert!(refused(&[s(&c), "--out", s(&dir)]).contains("already holds a campaign"));
    assert_eq!(rows(&dir), before);
    // Merging: not a shard, an incomplete set, shards of different campaigns.
    let m = t.path().join("m");
    assert!(refused(&["--merge", s(&dir), "--out", s(&m)]).contains("not a shard"));
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    ok(&[s(&c), "--shard", "1/2", "--out", s(&a)]);
    assert!(refused(&["--merge", s(&a), "--out", s(&m)]).contains("1 of 2 shards"));
    ok(&[s(&c), "--shard", "2/2", "--seed", "9", "--out", s(&b)]);
    assert!(refused(&["--merge", s(&a), s(&b), "--out", s(&m)]).contains("another campaign"));
}
