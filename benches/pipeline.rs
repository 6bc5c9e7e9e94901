//! Benchmark: a whole `dina run` as a user runs it, recording off (issue: one analogy pipeline).
//! Targets on this 2-core machine: the built-in demo's whole run (RINA, DINA, scores) at most
//! 0.6 s, and at most 1.25 times the same run with `--score none` (scores that cost little); a
//! rigid run at most 0.5 s as a whole process, the YCB marker in the mug against the banana
//! under 0.4 s.
//!
//! `cargo bench --bench pipeline`. Each case runs the `dina` binary as a process, seeds 0-6,
//! wall-clock time of the whole process: with the demo's interface from the interface cache
//! (the common case: a demo used against many targets), and with `--no-cache` (computed every
//! run). With `DINA_BASELINE_BIN=/path/to/older/dina`, the older binary runs the same cases
//! interleaved with this one (same seeds, alternating), so both are measured side by side in
//! one run on this machine of varying speed; the ratio of scores on to off is measured a second
//! time with the two cases interleaved seed by seed (3 rounds of 7 seeds).

#[path = "../tests/common/mod.rs"]
mod common;

use common::{median, BENCH_TARGET_TRANSFORM};
use std::process::Command;
use std::time::Instant;

/// One process run; its wall time (ms) and the total the run printed (ms), if any.
fn once(bin: &str, args: &[String], seed: u64) -> (f64, Option<f64>) {
    let t0 = Instant::now();
    let out = Command::new(bin).args(args).args(["--seed", &seed.to_string()]).output().expect("run dina");
    let wall = t0.elapsed().as_secs_f64() * 1000.0;
    assert!(out.status.success(), "{bin}: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let total = text
        .lines()
        .find(|l| l.contains("timings"))
        .and_then(|l| l.split("total ").nth(1))
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok());
    (wall, total)
}

fn main() {
    println!("threads: {}", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    let root = common::root();
    let new = env!("CARGO_BIN_EXE_dina").to_string();
    let baseline = std::env::var("DINA_BASELINE_BIN").ok().filter(|b| std::path::Path::new(b).is_file());
    if baseline.is_none() {
        println!("DINA_BASELINE_BIN not set (or not a file): this binary only");
    }
    let s = |x: &str| x.to_string();
    let mut cases: Vec<(&str, Vec<String>, f64)> = vec![
        ("built-in demo, whole run (RINA + DINA + scores)", vec![s("run")], 600.0),
        ("built-in demo, --score none", vec![s("run"), s("--score"), s("none")], 600.0),
    ];
    let ycb = root.join("../shared/data/objects/ycb");
    if ycb.is_dir() {
        for (name, demo, target) in [
            ("rigid: YCB mug on rack -> YCB mug", "tests/demos/ycb_mug_on_rack.toml", "025_mug"),
            ("rigid: YCB marker in mug -> YCB banana", "tests/demos/ycb_marker_in_mug.toml", "011_banana"),
        ] {
            let goal = if target == "011_banana" { 400.0 } else { 500.0 };
            let target = ycb.join(format!("{target}.obj")).display().to_string();
            let args =
                vec![s("run"), s(demo), s("--target"), target, s("--target-transform"), s(BENCH_TARGET_TRANSFORM)];
            cases.push((name, args, goal));
        }
    } else {
        println!("../shared/data absent: rigid benchmarks skipped");
    }
    // Medians of each case (this build, the baseline), for the ratio of scores on to off.
    let mut medians: Vec<(f64, Option<f64>)> = Vec::new();
    for (name, args, goal) in &cases {
        let mut cold_args = args.clone();
        cold_args.push(s("--no-cache"));
        // Fills each build's interface cache (the seed draws the demo's samples; a build's key
        // holds its own source, so the baseline's entries are its own).
        for seed in 0..7 {
            for bin in std::iter::once(&new).chain(&baseline) {
                once(bin, args, seed);
            }
        }
        let (mut new_ms, mut cold_ms, mut old_ms) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 0..7 {
            new_ms.push(once(&new, args, seed).0);
            cold_ms.push(once(&new, &cold_args, seed).0);
            if let Some(b) = &baseline {
                old_ms.push(once(b, args, seed).0);
            }
        }
        let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
        print!(
            "{name}: process median {:.0} ms (max {:.0}) [target <= {goal:.0} ms]; with --no-cache {:.0} ms (max {:.0})",
            median(new_ms.clone()),
            max(&new_ms),
            median(cold_ms.clone()),
            max(&cold_ms)
        );
        if !old_ms.is_empty() {
            print!("; baseline {:.0} ms (max {:.0})", median(old_ms.clone()), max(&old_ms));
        }
        println!(", 7 seeds");
        medians.push((median(new_ms), (!old_ms.is_empty()).then(|| median(old_ms))));
    }
    let (on, off) = (medians[0], medians[1]);
    print!("built-in demo, scores on / off (the medians above): {:.2}x [target <= 1.25x]", on.0 / off.0);
    if let (Some(a), Some(b)) = (on.1, off.1) {
        print!("; baseline {:.2}x", a / b);
    }
    println!();
    // The cases above run one after the other, so a drift of the machine's speed between them
    // moves the ratio; here each seed runs scores on, then off, by each build in turn.
    let builds: Vec<&str> = std::iter::once(new.as_str()).chain(baseline.as_deref()).collect();
    let mut paired: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); builds.len()];
    for _round in 0..3 {
        for seed in 0..7 {
            for (k, bin) in builds.iter().enumerate() {
                paired[k].0.push(once(bin, &cases[0].1, seed).0);
                paired[k].1.push(once(bin, &cases[1].1, seed).0);
            }
        }
    }
    for (k, (on, off)) in paired.into_iter().enumerate() {
        let name = if k == 0 { "this build" } else { "baseline" };
        println!(
            "built-in demo, interleaved ({name}): scores on {:.0} ms, off {:.0} ms, {:.2}x [target <= 1.25x], 3 x 7 seeds",
            median(on.clone()),
            median(off.clone()),
            median(on) / median(off)
        );
    }
}
