//! Benchmark: the Delaunay tetrahedralisation behind every IBS, on surface samples of the
//! built-in ring on its peg (with the bounding shell, as the IBS builds it), at the sizes dina
//! uses: a recorded iteration's IBS (1200 + 1200 samples), the ITF's (5000 + 5000).
//!
//! `cargo bench --bench delaunay [-- RUNS]`: the median and the fastest of RUNS builds (15), and
//! a fingerprint of the tetrahedra (every live slot's vertices and neighbours, in slot order).
//! To compare two builds, run their binaries one after the other, alternately: a change meant
//! to keep the tetrahedra keeps the fingerprint.

use dina::builtin::default_scene;
use dina::geometry::delaunay::Delaunay;
use dina::interface::shell::bounding_shell;
use dina::sampling::sample_surface;
use rand::SeedableRng;
use std::time::Instant;

fn main() {
    let runs: usize = match std::env::args().nth(1).filter(|a| a != "--bench").map(|a| a.parse()) {
        None => 15,
        Some(Ok(n)) if (1..=1000).contains(&n) => n,
        Some(_) => {
            eprintln!("usage: delaunay [RUNS], RUNS from 1 to 1000");
            std::process::exit(2);
        }
    };
    let (rack, ring) = default_scene();
    for per_object in [1200, 5000] {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let a = sample_surface(&rack, per_object, &mut rng).points;
        let s = sample_surface(&ring, per_object, &mut rng).points;
        let points: Vec<_> = a.iter().chain(&s).copied().chain(bounding_shell(&a, &s)).collect();
        let mut print = 0;
        let mut times: Vec<f64> = (0..runs)
            .map(|_| {
                let t = Instant::now();
                let dt = Delaunay::new(&points).expect("distinct samples");
                let ms = t.elapsed().as_secs_f64() * 1e3;
                print = fingerprint(&dt);
                ms
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!(
            "{} points ({per_object} + {per_object} samples and the shell): median {:.2} ms, fastest {:.2} ms over {runs} builds; tetrahedra {print:016x}",
            points.len(),
            times[runs / 2],
            times[0]
        );
    }
}

/// A hash of every live tet slot (its index, vertices and neighbours), in slot order: equal for
/// two builds exactly when they made the same tetrahedra in the same slots.
fn fingerprint(dt: &Delaunay) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for (t, tet) in dt.tets() {
        (t, tet.v, tet.n).hash(&mut h);
    }
    h.finish()
}
