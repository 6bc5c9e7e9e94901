//! Benchmark: sampling + Voronoi (IBS) + ITF + distances for 5000 + 5000 samples.
//! Target (foundation issue): at most 100 ms on a 2-core machine.
//!
//! `cargo bench --bench itf`: the YCB mug beside the mug rack from `../shared/data` when present,
//! and the built-in ring on the peg always.

use dina::builtin::default_scene;
use dina::geometry::{Matrix4, Point3, Vector3};
use dina::interface::{Interaction, InterfaceSettings};
use dina::mesh::load::{load_mesh, DEFAULT_WELD_TOLERANCE};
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
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if data.is_dir() {
        let rack = load_mesh(&data.join("objects/rigid/simple_rack.obj"), DEFAULT_WELD_TOLERANCE).expect("rack").mesh;
        let mug = load_mesh(&data.join("objects/ycb/025_mug.obj"), DEFAULT_WELD_TOLERANCE).expect("mug").mesh;
        let (rlo, rhi) = rack.bounds().unwrap();
        let (mlo, mhi) = mug.bounds().unwrap();
        let target =
            Point3::new(rhi.x + 0.5 * (mhi.x - mlo.x) + 0.01, 0.5 * (rlo.y + rhi.y), rhi.z - 0.5 * (mhi.z - mlo.z));
        let shift = target - nalgebra::center(&mlo, &mhi);
        let mug = mug.transformed(&Matrix4::new_translation(&Vector3::new(shift.x, shift.y, shift.z)));
        bench("YCB mug beside the rack, 5000 + 5000", &rack, &mug);
    } else {
        println!("../shared/data absent: real-mesh benchmark skipped");
    }
}
