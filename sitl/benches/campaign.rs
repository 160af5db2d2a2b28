//! Campaign throughput: 8 runs of params/campaigns/cross-medium-dispersed.toml (36 s simulated
//! each) with 1 and 2 jobs, rows written, no plots. Criterion's throughput line ("elem/s") is
//! simulated seconds per wall second. `cargo bench -p sitl --bench campaign`.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use sitl::campaign::{file::read_inputs, fly_local, Campaign, LocalOptions};

const RUNS: u64 = 8;

fn campaign() -> Campaign {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../params/campaigns/cross-medium-dispersed.toml");
    let inputs =
        read_inputs(&file, &Default::default(), Some(RUNS), None).expect("bundled campaign");
    Campaign::build(inputs).expect("valid campaign")
}

fn bench(c: &mut Criterion) {
    let camp = campaign();
    let simulated_s = RUNS * 36;
    let mut g = c.benchmark_group("campaign_cross_medium_8_runs");
    g.sample_size(10);
    g.throughput(Throughput::Elements(simulated_s));
    let stop = AtomicBool::new(false);
    for jobs in [1usize, 2] {
        g.bench_function(format!("jobs_{jobs}"), |b| {
            b.iter_batched(
                || tempfile::tempdir().expect("temp dir"),
                |dir| {
                    let opts = LocalOptions {
                        jobs,
                        shard: None,
                        resume: false,
                        keep_logs: false,
                        plots: false,
                        progress: false,
                    };
                    fly_local(&camp, &dir.path().join("c"), &opts, &stop).expect("campaign");
                    dir
                },
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
