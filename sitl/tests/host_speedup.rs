//! `--speedup` changes only how long the loop sleeps: the same run (no commands) at speedup 1,
//! 25 and unpaced writes byte-identical state CSVs. The in-process test with scripted commands
//! and wall-clock jitter is `sim::runner::tests::test_pacing_does_not_change_what_is_computed`.

mod host_support;

use host_support::start;

fn run_csv(speedup: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let sitl = start(
        dir.path(),
        &[
            "--speedup",
            speedup,
            "--duration",
            "1.5",
            "--csv-rate",
            "1000",
        ],
    );
    let csv = sitl.csv.clone();
    let done = sitl.wait();
    assert!(done.status.success(), "{done:#?}");
    std::fs::read_to_string(csv).unwrap()
}

#[test]
fn test_speedup_gives_the_same_trajectory() {
    let real_time = run_csv("1");
    let fast = run_csv("25");
    let unpaced = run_csv("inf");
    assert_eq!(real_time.lines().count(), 1501);
    assert!(
        real_time == fast,
        "speedup 25 computed a different trajectory"
    );
    assert!(
        real_time == unpaced,
        "unpaced computed a different trajectory"
    );
}
