//! Benchmark: what recording costs (issue: the debugger answers "why"). Target on this 2-core
//! machine: `dina run --record` of the built-in demo with the default recording at most 1.5
//! times `dina run` in whole-process wall time, its recording no bigger than 1.5 times the
//! 16.2 MB of the build before the recording's cost was cut (22b04b7).
//!
//! `cargo bench --bench recording`. Both cases run the `dina` binary as a process, in turn for
//! seeds 0 to 4, `DINA_BENCH_ROUNDS` rounds (default 4); medians. With
//! `DINA_BASELINE_BIN=/path/to/older/dina`, the older binary runs the same cases interleaved
//! with this one, so both are measured side by side on this machine of varying speed.

#[path = "../tests/common/mod.rs"]
mod common;

use common::median;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

/// Wall time of one whole `dina run` (ms), recording to `record` if given.
fn once(bin: &Path, seed: u64, out: &Path, record: Option<&Path>) -> f64 {
    let mut c = Command::new(bin);
    c.args(["run", "--seed", &seed.to_string(), "--output", out.to_str().unwrap()]);
    if let Some(r) = record {
        c.args(["--record", r.to_str().unwrap()]);
    }
    let t = Instant::now();
    let status = c.stdout(Stdio::null()).stderr(Stdio::null()).status().expect("run dina");
    assert!(status.success(), "{} failed", bin.display());
    t.elapsed().as_secs_f64() * 1000.0
}

fn main() {
    let rounds: usize = std::env::var("DINA_BENCH_ROUNDS").ok().and_then(|s| s.parse().ok()).unwrap_or(4).clamp(1, 100);
    let mut bins = vec![("this build", std::path::PathBuf::from(env!("CARGO_BIN_EXE_dina")))];
    if let Some(b) = std::env::var_os("DINA_BASELINE_BIN") {
        bins.push(("baseline", b.into()));
    }
    let dir = std::env::temp_dir().join(format!("dina-bench-recording-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let (out, rec) = (dir.join("o.json"), dir.join("r.rrd"));
    // One untimed run of each seed and build first: it fills that build's interface cache
    // (the seed draws the demo's samples).
    for seed in 0..5 {
        for (_, bin) in &bins {
            once(bin, seed, &out, None);
        }
    }
    let mut times = vec![(Vec::new(), Vec::new(), 0u64); bins.len()];
    for _ in 0..rounds {
        for seed in 0..5 {
            for (k, (_, bin)) in bins.iter().enumerate() {
                times[k].0.push(once(bin, seed, &out, None));
                times[k].1.push(once(bin, seed, &out, Some(&rec)));
                times[k].2 = std::fs::metadata(&rec).map(|m| m.len()).unwrap_or(0);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    for ((name, _), (run, record, size)) in bins.iter().zip(times) {
        let (run, record) = (median(run), median(record));
        println!(
            "{name}: dina run {run:.0} ms, --record {record:.0} ms: {:.2}x [target <= 1.5x]; recording {:.1} MB [target <= 24.3 MB]",
            record / run,
            size as f64 / 1e6
        );
    }
}
