//! Benchmark: RINA with 10 restarts (issue: rigid interaction analogy). Targets on this 2-core
//! machine: at most 0.5 s with recording off, at most twice that recording every iteration.
//!
//! `cargo bench --bench rina`. Recording off is timed in-process (ITF extraction excluded, as it
//! is done once per demo); recording is timed through the `dina` binary, which prints its RINA
//! time: every iteration's snapshot recorded with no per-iteration IBS (`--ibs-every 0`, the
//! default), with the IBS every 20th iteration, and with the IBS every iteration.

#[path = "../tests/common/mod.rs"]
mod common;

use common::{bench_target, median, BENCH_TARGET_TRANSFORM};
use dina::demo::Demo;
use dina::interface::cache::InterfaceCache;
use dina::optimise::Silent;
use dina::pipeline::{Analogy, Options};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

fn in_process(name: &str, demo: &Path, target: &str) {
    let d = Demo::load(demo).expect("demo");
    let l = dina::pipeline::load_demo(&d, dina::mesh::load::DEFAULT_WELD_TOLERANCE).expect("demo");
    let (options, cache) = (Options::default(), InterfaceCache::default());
    let analogy =
        Analogy::from_loaded(&d, l.anchor, l.source, bench_target(target), &options, &cache).expect("analogy");
    let times: Vec<f64> = (0..7)
        .map(|seed| {
            let t0 = Instant::now();
            let r = analogy.rina(seed, &Silent);
            std::hint::black_box(r.best);
            t0.elapsed().as_secs_f64() * 1000.0
        })
        .collect();
    println!(
        "{name}, recording off: median {:.0} ms (min {:.0}, max {:.0}) over 7 seeds [target <= 500 ms]",
        median(times.clone()),
        times.iter().cloned().fold(f64::INFINITY, f64::min),
        times.iter().cloned().fold(0.0, f64::max)
    );
}

fn with_recording(name: &str, demo: &Path, target: &str, ibs_every: &str) {
    let rec = std::env::temp_dir().join(format!("dina-bench-{}.rrd", std::process::id()));
    let times: Vec<f64> = (0..3)
        .map(|seed| {
            let out = Command::new(env!("CARGO_BIN_EXE_dina"))
                .args([
                    "run",
                    demo.to_str().unwrap(),
                    "--target",
                    target,
                    "--target-transform",
                    BENCH_TARGET_TRANSFORM,
                    "--seed",
                    &seed.to_string(),
                ])
                .args(["--record", rec.to_str().unwrap(), "--ibs-every", ibs_every])
                .output()
                .expect("run dina");
            let text = String::from_utf8_lossy(&out.stdout);
            let line = text
                .lines()
                .find(|l| l.contains("timings"))
                .unwrap_or_else(|| panic!("no timings: {text} {}", String::from_utf8_lossy(&out.stderr)));
            let rina = line
                .split("RINA ")
                .nth(1)
                .and_then(|s| s.split(' ').next())
                .and_then(|s| s.parse::<f64>().ok())
                .expect("RINA time");
            rina
        })
        .collect();
    let size = std::fs::metadata(&rec).map(|m| m.len()).unwrap_or(0);
    let _ = std::fs::remove_file(&rec);
    println!("{name}, recording every iteration (--ibs-every {ibs_every}): median {:.0} ms over 3 seeds, {:.1} MB [target <= 1000 ms]", median(times), size as f64 / 1e6);
}

fn main() {
    println!("threads: {}", rayon::current_num_threads());
    let root = common::root();
    let mut cases = vec![(
        "built-in mug on rack -> builtin:tall_mug",
        root.join("tests/demos/builtin_mug_on_rack.toml"),
        "builtin:tall_mug".to_string(),
    )];
    let ycb = root.join("../shared/data/objects/ycb/025_mug.obj");
    if ycb.is_file() {
        cases.push((
            "YCB mug on rack -> YCB mug (random pose)",
            root.join("tests/demos/ycb_mug_on_rack.toml"),
            ycb.display().to_string(),
        ));
        let pitcher = root.join("../shared/data/objects/ycb/019_pitcher_base.obj");
        cases.push((
            "YCB mug on rack -> YCB pitcher",
            root.join("tests/demos/ycb_mug_on_rack.toml"),
            pitcher.display().to_string(),
        ));
    } else {
        println!("../shared/data absent: real-mesh benchmarks skipped");
    }
    for (name, demo, target) in &cases {
        in_process(name, demo, target);
        for k in ["0", "20", "1"] {
            with_recording(name, demo, target, k);
        }
    }
}
