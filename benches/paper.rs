//! Benchmark: the paper preset's RINA + DINA time per pair against the default's (issue: the
//! paper as the paper ran it; goal: at most 2x), both measured in one run, alternating pair by
//! pair, on the realistic benchmark's hand pairs with another object (every fourth of them, 13
//! pairs), on one thread (as `dina eval` runs each job) and on every core (as `dina run` does).
//! The demo's interface is computed before the timing starts; scoring is not timed.
//!
//! `cargo bench --bench paper`.

#[path = "../tests/common/mod.rs"]
mod common;

use dina::demo::Demo;
use dina::interface::cache::InterfaceCache;
use dina::optimise::Silent;
use dina::pipeline::variant::variant;
use dina::pipeline::{Analogy, Options};
use std::time::Instant;

/// RINA's and DINA's times (ms) of one analogy, scoring off.
fn rina_dina_ms(analogy: &Analogy) -> [f64; 2] {
    let t = Instant::now();
    let rina = analogy.rina(analogy.demo.interface.seed, &Silent);
    let rina_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    std::hint::black_box(analogy.dina_after(&rina, &Silent));
    [rina_ms, t.elapsed().as_secs_f64() * 1e3]
}

fn main() {
    let root = common::root();
    if common::shared_data().is_none() {
        println!("../shared/data absent: paper-preset benchmark skipped");
        return;
    }
    let pairs = common::paper_bench_pairs(&root);
    let cache = InterfaceCache::default();
    let options = |name: &str| Options { variant: variant(name).expect("a variant"), ..Options::default() };
    let (ours, paper) = (options("dina"), options("paper"));
    let mut analogies = Vec::new();
    for (demo, target) in &pairs {
        let d = Demo::load(demo).expect("demo");
        let l = dina::pipeline::load_demo(&d, dina::mesh::load::DEFAULT_WELD_TOLERANCE).expect("demo");
        let (anchor, source) = (l.anchor, l.source);
        let target =
            dina::mesh::load::load_mesh(target, dina::mesh::load::DEFAULT_WELD_TOLERANCE).expect("target").mesh;
        let a = Analogy::from_loaded(&d, anchor.clone(), source.clone(), target.clone(), &ours, &cache).expect("ours");
        let p = Analogy::from_loaded(&d, anchor, source, target, &paper, &cache).expect("paper");
        analogies.push((a, p));
    }
    let cores = rayon::current_num_threads();
    for threads in [1, cores] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a pool");
        let (mut o, mut p) = (Vec::new(), Vec::new());
        pool.install(|| {
            for (a, b) in &analogies {
                o.push(rina_dina_ms(a));
                p.push(rina_dina_ms(b));
            }
        });
        // Mean RINA (k = 0) or DINA (k = 1) time, and their sum.
        let mean = |v: &[[f64; 2]], k: usize| v.iter().map(|x| x[k]).sum::<f64>() / v.len().max(1) as f64;
        let total = |v: &[[f64; 2]]| mean(v, 0) + mean(v, 1);
        let ratios: Vec<f64> = p.iter().zip(&o).map(|(p, o)| (p[0] + p[1]) / (o[0] + o[1])).collect();
        println!(
            "{} pairs, {threads} thread(s): RINA + DINA per pair, ours {:.0} ms, paper preset {:.0} ms: {:.2}x (median pair {:.2}x, worst {:.2}x) [goal <= 2x]; RINA {:.0} and {:.0} ms, DINA {:.0} and {:.0} ms",
            pairs.len(),
            total(&o),
            total(&p),
            total(&p) / total(&o),
            common::median(ratios.clone()),
            ratios.iter().cloned().fold(0.0, f64::max),
            mean(&o, 0),
            mean(&p, 0),
            mean(&o, 1),
            mean(&p, 1),
        );
    }
}
