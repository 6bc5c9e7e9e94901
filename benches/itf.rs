//! Benchmark: sampling + Voronoi (IBS) + ITF + distances for 5000 + 5000 samples.
//! Target (foundation issue): at most 100 ms on a 2-core machine.
//!
//! `cargo bench --bench itf`: the built-in ring on the peg, and the YCB mug hanging on the mug
//! rack (`tests/demos/ycb_mug_on_rack.toml`, meshes from `../shared/data`) when present.

#[path = "../tests/common/mod.rs"]
mod common;

use dina::builtin::default_scene;
use dina::interface::{Interaction, InterfaceSettings};
use dina::mesh::load::DEFAULT_WELD_TOLERANCE;
use dina::mesh::Mesh;
use std::time::{Duration, Instant};

fn bench(name: &str, anchor: &Mesh, source: &Mesh) {
    let runs = 15;
    let mut total = Vec::new();
    let mut stages = Vec::new();
    let mut itf_len = 0;
    for seed in 0..runs {
        let settings = InterfaceSettings { seed, ..Default::default() };
        let t = Instant::now();
        let it = Interaction::compute(anchor, source, &settings).expect("interaction");
        total.push(t.elapsed());
        stages.push(it.timings);
        itf_len = it.itf.len();
    }
    let mut sorted = total.clone();
    sorted.sort();
    let median = sorted[runs as usize / 2];
    let mean = |f: &dyn Fn(&dina::interface::StageTimings) -> Duration| {
        stages.iter().map(f).sum::<Duration>().as_secs_f64() * 1000.0 / runs as f64
    };
    println!(
        "{name}: median {:.1} ms, min {:.1} ms, max {:.1} ms over {runs} seeds (sampling {:.1} ms, IBS {:.1} ms, ITF {:.1} ms on average; ITF {itf_len} points) [target <= 100 ms]",
        median.as_secs_f64() * 1000.0,
        sorted[0].as_secs_f64() * 1000.0,
        sorted[runs as usize - 1].as_secs_f64() * 1000.0,
        mean(&|s| s.sampling),
        mean(&|s| s.ibs),
        mean(&|s| s.itf),
    );
}

fn main() {
    println!("threads: {}", rayon::current_num_threads());
    let (rack, ring) = default_scene();
    bench("built-in ring on peg, 5000 + 5000", &rack, &ring);
    let demo = common::root().join("tests/demos/ycb_mug_on_rack.toml");
    match dina::demo::Demo::load(&demo).map_err(|e| e.to_string()).and_then(|d| {
        let invalid = |e: &dyn std::fmt::Display| format!("{}: {e}", demo.display());
        let anchor = d.anchor.mesh(DEFAULT_WELD_TOLERANCE).map_err(|e| invalid(&e))?.0;
        Ok((anchor, d.source.mesh(DEFAULT_WELD_TOLERANCE).map_err(|e| invalid(&e))?.0))
    }) {
        Ok((rack, mug)) => bench("YCB mug hanging on the rack, 5000 + 5000", &rack, &mug),
        Err(e) => println!("real-mesh benchmark skipped ({e}); it needs ../shared/data"),
    }
}
