//! Benchmark: would a far field of the target make the paper preset's L_ITF cheap enough for
//! issue 11's speed goal? (It does not, without errors we do not accept; so dina has none.)
//!
//! The paper preset's RINA runs on the paper bench's 13 pairs, its poses kept; its ITF queries
//! (every ITF point at every iteration of every restart) are then replayed, one way after the
//! other in one run:
//! - **exact**, as RINA makes them (each point's search bounded by its last nearest triangle);
//! - **field**: where the interpolated distance is at least `BAND`, d(p, O_t) is the trilinear
//!   interpolation of exact distances at the nodes of a lattice of step `CELL` (each restart
//!   computes its nodes when first needed), else exact;
//! - **smooth field**: the same, but only in cells whose nodes' distance gradients turn by less
//!   than `TURN` (away from edges and the medial axis, where interpolation errs most).
//!
//! It prints where the exact queries' time goes by distance, and each way's time and its error
//! against exact. `cargo bench --bench far_field` (about 3 minutes).

#[path = "../tests/common/mod.rs"]
mod common;

use dina::distance::SurfaceDistance;
use dina::geometry::{Point3, Vector3};
use dina::interface::cache::InterfaceCache;
use dina::optimise::observer::{Observer, Snapshot};
use dina::pipeline::{variant, Analogy, Options};
use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Instant;

/// Distance from the target beyond which the field is used, its lattice step, and the largest
/// turn (radians) of the gradient across a cell for the smooth field.
const BAND: f64 = 0.01;
const CELL: f64 = 0.004;
const TURN: f64 = 0.2;

/// Keeps RINA's iterations (the restart and pose of each).
struct Poses(Mutex<Vec<Snapshot>>);

impl Observer for Poses {
    fn rina_iteration(&self, s: Snapshot) {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).push(s);
    }
}

/// Exact distance at a lattice node and its unit gradient, computed once per restart.
type Nodes = HashMap<[i64; 3], (f64, Vector3<f64>), foldhash::fast::FixedState>;

/// The exact query, warm-started as RINA's is.
fn exact(target: &SurfaceDistance, x: &Point3<f64>, hint: &mut u32) -> f64 {
    let c = if *hint == u32::MAX { target.closest(x) } else { target.closest_near(x, *hint) };
    *hint = c.triangle;
    c.distance
}

/// The trilinear interpolation at `x` of the exact distances at its cell's corners, or None
/// when `smooth` asks for gradients within `TURN` of each other and they are not.
fn field(target: &SurfaceDistance, nodes: &mut Nodes, x: &Point3<f64>, hint: u32, smooth: bool) -> Option<f64> {
    let lo = target.bounds().0;
    let f = Vector3::from_fn(|a, _| (x[a] - lo[a]) / CELL);
    let base = f.map(f64::floor);
    let mut corner = [(0.0, Vector3::zeros()); 8];
    for (c, value) in corner.iter_mut().enumerate() {
        let idx = [0, 1, 2].map(|a| base[a] as i64 + ((c >> a) & 1) as i64);
        *value = *nodes.entry(idx).or_insert_with(|| {
            let node = lo + Vector3::from_fn(|a, _| idx[a] as f64 * CELL);
            let n = if hint == u32::MAX { target.closest(&node) } else { target.closest_near(&node, hint) };
            (n.distance, (node - n.point) / n.distance)
        });
    }
    if smooth {
        let cos = TURN.cos();
        let turns = (0..8).any(|i| (i + 1..8).any(|j| corner[i].1.dot(&corner[j].1) < cos));
        if turns {
            return None;
        }
    }
    let w = f - base;
    let weight = |c: usize| (0..3).map(|a| if (c >> a) & 1 == 1 { w[a] } else { 1.0 - w[a] }).product::<f64>();
    Some((0..8).map(|c| weight(c) * corner[c].0).sum())
}

/// Distance bins (upper bounds, metres) of the exact queries' time.
const BINS: [f64; 6] = [0.002, 0.005, 0.01, 0.02, 0.04, f64::INFINITY];

fn main() {
    let root = common::root();
    if common::shared_data().is_none() {
        println!("../shared/data absent: far-field benchmark skipped");
        return;
    }
    let cache = InterfaceCache::default();
    let options = Options { variant: variant("paper").expect("the paper variant"), ..Options::default() };
    let (mut count, mut nanos) = ([0usize; BINS.len()], [0f64; BINS.len()]);
    let mut seconds = [0.0; 3];
    let mut errors: [Vec<f64>; 2] = Default::default();
    let mut used = [0usize; 2];
    for (demo_path, target_path) in common::paper_bench_pairs(&root) {
        let demo = dina::demo::Demo::load(&demo_path).expect("demo");
        let target =
            dina::mesh::load::load_mesh(&target_path, dina::mesh::load::DEFAULT_WELD_TOLERANCE).expect("target").mesh;
        let analogy = Analogy::prepare_on(&demo, target, &options, &cache).expect("analogy");
        let poses = Poses(Mutex::new(Vec::new()));
        analogy.rina(analogy.demo.interface.seed, &poses);
        let poses = poses.0.into_inner().unwrap_or_else(|e| e.into_inner());
        let objective = analogy.setup.objective();
        let points = |s: &Snapshot| -> Vec<Point3<f64>> {
            objective
                .itf_points
                .iter()
                .map(|p| Point3::from(s.pose.rotation * (p - s.pose.pivot) + s.pose.translation))
                .collect()
        };
        let restarts = poses.iter().map(|s| s.restart + 1).max().unwrap_or(0);

        let mut hints = vec![vec![u32::MAX; objective.itf_points.len()]; restarts];
        let mut truth = Vec::new();
        let t = Instant::now();
        for s in &poses {
            for (x, hint) in points(s).into_iter().zip(hints[s.restart].iter_mut()) {
                truth.push(exact(objective.target, &x, hint));
            }
        }
        seconds[0] += t.elapsed().as_secs_f64();
        // Again, each query timed (the clock's cost kept out of the comparison above).
        let mut hints = vec![vec![u32::MAX; objective.itf_points.len()]; restarts];
        for s in &poses {
            for (x, hint) in points(s).into_iter().zip(hints[s.restart].iter_mut()) {
                let q = Instant::now();
                let d = exact(objective.target, &x, hint);
                let bin = BINS.iter().position(|&b| d < b).unwrap_or(BINS.len() - 1);
                (count[bin], nanos[bin]) = (count[bin] + 1, nanos[bin] + q.elapsed().as_nanos() as f64);
            }
        }

        for (way, smooth) in [false, true].into_iter().enumerate() {
            let mut hints = vec![vec![u32::MAX; objective.itf_points.len()]; restarts];
            let mut nodes: Vec<Nodes> = (0..restarts).map(|_| Nodes::default()).collect();
            let mut got = Vec::with_capacity(truth.len());
            let t = Instant::now();
            for s in &poses {
                for (x, hint) in points(s).into_iter().zip(hints[s.restart].iter_mut()) {
                    let d = match field(objective.target, &mut nodes[s.restart], &x, *hint, smooth) {
                        Some(d) if d >= BAND => {
                            used[way] += 1;
                            d
                        }
                        _ => exact(objective.target, &x, hint),
                    };
                    got.push(d);
                }
            }
            seconds[way + 1] += t.elapsed().as_secs_f64();
            errors[way].extend(got.iter().zip(&truth).map(|(g, e)| (g - e).abs()));
        }
    }
    let queries: usize = count.iter().sum();
    let total: f64 = nanos.iter().sum();
    println!("{queries} ITF queries of the paper preset's RINA on 13 pairs; exact, by distance to the target:");
    for (k, b) in BINS.iter().enumerate() {
        println!(
            "  d < {:>5.1} mm: {:4.1} % of the queries, {:4.0} ns each, {:4.1} % of the time",
            b * 1e3,
            100.0 * count[k] as f64 / queries as f64,
            nanos[k] / count[k].max(1) as f64,
            100.0 * nanos[k] / total
        );
    }
    println!("exact: {:.0} ms", seconds[0] * 1e3);
    for (way, name) in ["field", "smooth field"].iter().enumerate() {
        let e = &mut errors[way];
        e.sort_by(f64::total_cmp);
        let at = |q: f64| e[((e.len() - 1) as f64 * q) as usize] * 1e6;
        println!(
            "{name} (band {} mm, cell {} mm{}): {:.0} ms ({:.0} % of exact), {:.0} % of the queries from the field; error mean {:.1} um, p99 {:.0} um, p99.9 {:.0} um, max {:.0} um",
            BAND * 1e3,
            CELL * 1e3,
            if way == 1 { format!(", turn < {TURN} rad") } else { String::new() },
            seconds[way + 1] * 1e3,
            100.0 * seconds[way + 1] / seconds[0],
            100.0 * used[way] as f64 / queries as f64,
            e.iter().sum::<f64>() / e.len() as f64 * 1e6,
            at(0.99),
            at(0.999),
            at(1.0),
        );
    }
}
