//! Benchmark: DINA, the deformable step (issue: articulated hands). Targets on this 2-core
//! machine: the DINA phase (200 iterations, the default) at most 0.5 s for the built-in and
//! the CC0 hand; RINA + DINA together at most 1 s. Recording off, in-process; the ITF is
//! extracted once per demo and not timed. Also reports the recording's size for the default
//! run through the `dina` binary (issue: recordings, at most 30 MB).
//!
//! `cargo bench --bench dina`.

#[path = "../tests/common/mod.rs"]
mod common;

use common::{bench_target, median};
use dina::demo::Demo;
use dina::interface::cache::InterfaceCache;
use dina::optimise::Silent;
use dina::pipeline::{Analogy, Options};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

fn bench(name: &str, demo: &Path, target: &str) {
    let d = Demo::load(demo).expect("demo");
    let l = dina::pipeline::load_demo(&d, dina::mesh::load::DEFAULT_WELD_TOLERANCE).expect("demo");
    let (options, cache) = (Options::default(), InterfaceCache::default());
    let analogy =
        Analogy::from_loaded(&d, l.anchor, l.source, bench_target(target), &options, &cache).expect("analogy");
    let hand = analogy.hand.as_ref().unwrap_or_else(|| panic!("{}: not a hand demo", demo.display()));
    let (mut rina_ms, mut dina_ms, mut both_ms) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..7 {
        let t0 = Instant::now();
        let rina = analogy.rina(seed, &Silent);
        let t1 = Instant::now();
        let result = analogy.dina(&rina.best().pose, &Silent).expect("DINA");
        std::hint::black_box(result.terms);
        let t2 = Instant::now();
        rina_ms.push((t1 - t0).as_secs_f64() * 1e3);
        dina_ms.push((t2 - t1).as_secs_f64() * 1e3);
        both_ms.push((t2 - t0).as_secs_f64() * 1e3);
    }
    println!(
        "{name} ({} vertices): DINA median {:.0} ms (max {:.0}) [target <= 500]; RINA {:.0} ms; RINA + DINA {:.0} ms (max {:.0}) [target <= 1000], 7 seeds",
        hand.model.rest.vertices.len(),
        median(dina_ms.clone()),
        dina_ms.iter().cloned().fold(0.0, f64::max),
        median(rina_ms),
        median(both_ms.clone()),
        both_ms.iter().cloned().fold(0.0, f64::max),
    );
}

fn recording_size() {
    let rec = std::env::temp_dir().join(format!("dina-bench-dina-{}.rrd", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_dina")).args(["run", "--record", rec.to_str().unwrap()]).output();
    let size = std::fs::metadata(&rec).map(|m| m.len()).unwrap_or(0);
    let _ = std::fs::remove_file(&rec);
    match out {
        Ok(o) if o.status.success() => {
            println!("default run (RINA + DINA), recorded: {:.1} MB [target <= 30 MB]", size as f64 / 1e6)
        }
        _ => println!("default run failed to record"),
    }
}

fn main() {
    println!("threads: {}", rayon::current_num_threads());
    let root = common::root();
    bench(
        "built-in hand on can -> builtin:slim_can",
        &root.join("tests/demos/builtin_hand_on_can.toml"),
        "builtin:slim_can",
    );
    let ycb = root.join("../shared/data/objects/ycb");
    if ycb.is_dir() {
        for t in ["002_master_chef_can", "006_mustard_bottle", "010_potted_meat_can"] {
            bench(
                &format!("CC0 hand on YCB soup can -> YCB {t}"),
                &root.join("tests/demos/cc0_hand_on_soup_can.toml"),
                &ycb.join(format!("{t}.obj")).display().to_string(),
            );
        }
    } else {
        println!("../shared/data absent: CC0-hand benchmarks skipped");
    }
    recording_size();
}
