//! Benchmark: how the cost of a whole run grows, each figure a whole `dina` process as a user
//! runs it (wall time and peak resident memory, from `wait4`). Prints three markdown tables:
//! - against the target's size: the rigid marker-in-mug demo on the YCB banana subdivided 0 to 3
//!   times (16k to 1.05M triangles; with `DINA_BENCH_LARGE=1` also 4 times, 4.2M), OBJ files
//!   written to the temporary folder once;
//! - against the ITF's size: the built-in demo's RINA (`--variant rina@objective.max_itf_points=N`)
//!   at 200 points to every ITF point;
//! - `dina eval`'s pairs per hour against its worker threads (1, 2, and every core when there are
//!   more): eight rigid jobs (two built-in demos, two targets each, two seeds).
//!
//! `cargo bench --bench growth` (needs `../shared/data`). The tables of `docs/benchmark.md`
//! ("How cost grows") are its output. With `DINA_BASELINE_BIN=/path/to/older/dina`, the older
//! binary runs each target size beside this one, alternately, in columns of its own.

#[path = "../tests/common/mod.rs"]
mod common;

use common::BENCH_TARGET_TRANSFORM;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// A finished process: wall time (s), peak resident memory (MB), what it printed (both streams).
struct Measured {
    wall: f64,
    peak_mb: f64,
    printed: String,
}

/// Runs `bin args` to its end and measures it. What it prints goes to a file (read after),
/// so that the child never waits on a full pipe while we wait on it. The child is waited for by
/// `wait4` (for its resource usage), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
fn measured(bin: &str, args: &[String]) -> Measured {
    let out_path = std::env::temp_dir().join(format!("dina-growth-{}.out", std::process::id()));
    let out = std::fs::File::create(&out_path).expect("temporary output file");
    let t0 = Instant::now();
    let child = Command::new(bin)
        .args(args)
        .stdout(out.try_clone().expect("output file"))
        .stderr(out)
        .spawn()
        .expect("start dina");
    let mut status = 0;
    // SAFETY: an all-zero rusage is valid for wait4 to fill.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: the pid is our child's, not yet waited for; `status` and `usage` are valid.
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    let wall = t0.elapsed().as_secs_f64();
    assert!(pid > 0 && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "{bin} {args:?} failed");
    let stdout = std::fs::read_to_string(&out_path).unwrap_or_default();
    let _ = std::fs::remove_file(&out_path);
    // Linux reports ru_maxrss in kilobytes.
    Measured { wall, peak_mb: usage.ru_maxrss as f64 / 1024.0, printed: stdout }
}

/// The median of `runs` measurements (wall and peak each).
fn median_of(runs: usize, f: impl Fn() -> Measured) -> (f64, f64, String) {
    let all: Vec<Measured> = (0..runs).map(|_| f()).collect();
    let stdout = all.last().map(|m| m.printed.clone()).unwrap_or_default();
    (
        common::median(all.iter().map(|m| m.wall).collect()),
        common::median(all.iter().map(|m| m.peak_mb).collect()),
        stdout,
    )
}

/// The slope of log(y) against log(x) between two points: 1 is linear growth.
fn exponent(x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
    (y1 / y0).ln() / (x1 / x0).ln()
}

/// The banana subdivided `levels` times, as an OBJ file in the temporary folder (written once).
fn subdivided_banana(banana: &Path, levels: usize) -> (PathBuf, usize) {
    let loaded = dina::mesh::load::load_mesh(banana, 0.0).expect("banana").mesh;
    let triangles = loaded.triangles.len() << (2 * levels);
    let path = std::env::temp_dir().join(format!("dina-growth-banana-{levels}.obj"));
    if !path.is_file() {
        let mesh = common::subdivided(loaded, levels);
        std::fs::write(&path, dina::mesh::write::obj_text(&mesh, "the YCB banana subdivided")).expect("write");
    }
    (path, triangles)
}

fn target_size(bin: &str, baseline: Option<&str>, data: &Path) {
    let banana = data.join("objects/ycb/011_banana.obj");
    let large = std::env::var_os("DINA_BENCH_LARGE").is_some();
    let levels: Vec<usize> = if large { (0..=4).collect() } else { (0..=3).collect() };
    println!("\n### Against the target's size\n");
    println!("`dina run tests/demos/ycb_marker_in_mug.toml --target BANANA_SUBDIVIDED.obj --target-transform ...` (scores on), median of 3 runs each.\n");
    match baseline {
        Some(b) => {
            println!("The older build (`DINA_BASELINE_BIN`, {b}) runs each case beside this one, alternately.\n");
            println!("| target triangles | wall (s) | peak memory (MB) | growth exponent of time | of memory | older build: wall (s) | its peak memory (MB) |");
            println!("|---|---|---|---|---|---|---|");
        }
        None => {
            println!("| target triangles | wall (s) | peak memory (MB) | growth exponent of time | of memory |");
            println!("|---|---|---|---|---|");
        }
    }
    let mut last: Option<(f64, f64, f64)> = None;
    for level in levels {
        let (path, n) = subdivided_banana(&banana, level);
        let args: Vec<String> = [
            "run",
            "tests/demos/ycb_marker_in_mug.toml",
            "--target",
            &path.display().to_string(),
            "--target-transform",
            BENCH_TARGET_TRANSFORM,
            "--output",
            &std::env::temp_dir().join("dina-growth.json").display().to_string(),
        ]
        .map(String::from)
        .to_vec();
        // This build and the older one alternately, so both meet the machine in the same state.
        let (mut ours, mut older) = (Vec::new(), Vec::new());
        for _ in 0..3 {
            ours.push(measured(bin, &args));
            if let Some(b) = baseline {
                older.push(measured(b, &args));
            }
        }
        let med = |runs: &[Measured], f: fn(&Measured) -> f64| common::median(runs.iter().map(f).collect());
        let (wall, peak) = (med(&ours, |m| m.wall), med(&ours, |m| m.peak_mb));
        let (et, em) = match last {
            Some((n0, w0, p0)) => {
                (format!("{:.2}", exponent(n0, w0, n as f64, wall)), format!("{:.2}", exponent(n0, p0, n as f64, peak)))
            }
            None => ("".into(), "".into()),
        };
        let older = match older.is_empty() {
            true => String::new(),
            false => format!(" {:.2} | {:.0} |", med(&older, |m| m.wall), med(&older, |m| m.peak_mb)),
        };
        println!("| {n} | {wall:.2} | {peak:.0} | {et} | {em} |{older}");
        last = Some((n as f64, wall, peak));
    }
}

fn itf_size(bin: &str) {
    println!("\n### Against the ITF's size\n");
    println!("`dina run --variant rina@objective.max_itf_points=N --score none` (the built-in demo, RINA only: 10 restarts of 80 iterations), median of 5 runs each.\n");
    println!("| ITF points in L_ITF | wall (s) | RINA (ms, as printed) | peak memory (MB) |");
    println!("|---|---|---|---|");
    for n in [200, 400, 800, 1600, 1_000_000] {
        let args: Vec<String> = ["run", "--variant", &format!("rina@objective.max_itf_points={n}"), "--score", "none"]
            .map(String::from)
            .to_vec();
        let (wall, peak, stdout) = median_of(5, || measured(bin, &args));
        let rina = stdout
            .lines()
            .find(|l| l.contains("timings"))
            .and_then(|l| l.split("RINA ").nth(1))
            .and_then(|s| s.split(' ').next())
            .unwrap_or("?")
            .to_string();
        let used = stdout
            .lines()
            .find(|l| l.contains("ITF") && l.contains("used"))
            .and_then(|l| l.split('(').nth(1))
            .and_then(|s| s.split(' ').next())
            .unwrap_or("?")
            .to_string();
        println!("| {used} | {wall:.2} | {rina} | {peak:.0} |");
    }
}

fn eval_workers(bin: &str) {
    let dir = std::env::temp_dir().join("dina-growth-eval");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let root = common::root();
    let demo = |name: &str| root.join("tests/demos").join(name).display().to_string();
    let manifest = format!(
        "seeds = [0, 1]\n\n[[pair]]\ndemo = \"{rack}\"\ntarget = \"builtin:tall_mug\"\n[[pair]]\ndemo = \"{rack}\"\ntarget = \"builtin:mug\"\n\
         [[pair]]\ndemo = \"{rack}\"\ntarget = \"builtin:tall_mug\"\nscale = 0.9\n[[pair]]\ndemo = \"{rack}\"\ntarget = \"builtin:mug\"\nscale = 1.1\n",
        rack = demo("builtin_mug_on_rack.toml"),
    );
    let path = dir.join("manifest.toml");
    std::fs::write(&path, manifest).expect("manifest");
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let mut counts = vec![1, 2];
    if cores > 2 {
        counts.push(cores);
    }
    println!("\n### `dina eval`'s pairs per hour against its worker threads\n");
    println!("Eight rigid jobs (the built-in mug-on-rack demo, four targets, two seeds), `dina eval MANIFEST --threads K`, median of 3 runs each, a fresh output folder each time.\n");
    println!("| worker threads | wall (s) | jobs per hour | peak memory (MB) |");
    println!("|---|---|---|---|");
    for k in counts.into_iter().filter(|&k| k <= cores) {
        let out = dir.join(format!("out-{k}"));
        let args: Vec<String> =
            ["--threads", &k.to_string(), "eval", &path.display().to_string(), "--out", &out.display().to_string()]
                .map(String::from)
                .to_vec();
        let (wall, peak, _) = median_of(3, || {
            let _ = std::fs::remove_dir_all(&out);
            measured(bin, &args)
        });
        println!("| {k} | {wall:.2} | {:.0} | {peak:.0} |", 8.0 * 3600.0 / wall);
    }
}

fn main() {
    let bin = env!("CARGO_BIN_EXE_dina");
    println!("threads: {}", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    let filter = std::env::args().skip(1).find(|a| !a.starts_with('-')).unwrap_or_default();
    let wanted = |name: &str| filter.is_empty() || name.contains(&filter);
    if wanted("itf") {
        itf_size(bin);
    }
    if wanted("eval") {
        eval_workers(bin);
    }
    if wanted("target") {
        let Some(data) = common::shared_data() else { return };
        let baseline = std::env::var("DINA_BASELINE_BIN").ok().filter(|b| Path::new(b).is_file());
        target_size(bin, baseline.as_deref(), &data);
    }
}
