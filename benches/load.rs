//! Benchmark: loading meshes. Target on this
//! 2-core machine: the two 520 kB YCB OBJ files of the held-out rigid analogy (power drill and
//! banana) loaded in under 15 ms, as `dina itf` times its loading.
//!
//! `cargo bench --bench load` prints, medians of 15:
//! - in this process, `load_mesh` of each file with dina's own OBJ reader and with tobj alone
//!   (the weld and the checks after them the same), interleaved;
//! - the banana written as an ASCII PLY and a binary STL, each loaded and checked;
//! - with `DINA_BASELINE_BIN=/path/to/older/dina`, the loading time `dina itf` prints for the two
//!   files, this binary and the older one interleaved (7 runs each), so both are measured side by
//!   side in one run on this machine of varying speed;
//! - with `DINA_BENCH_LARGE=1`, the banana subdivided 4 times (4.2 million triangles, a 179 MB
//!   OBJ written to the temporary folder once) loaded by both readers, and by the older binary
//!   when given (`dina itf --samples 50` on it; its loading time as printed).

#[path = "../tests/common/mod.rs"]
mod common;

use common::median;
use dina::mesh::load::{load_mesh_with, MeshReader, DEFAULT_WELD_TOLERANCE};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}

/// CPU time of this thread (ms): what the machine's other work does not lengthen.
fn cpu_ms() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `t` is a valid timespec for the call to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 / 1e6
}

/// Loading times (wall, CPU; ms) of each reader on `files` one after the other, `runs` times,
/// the readers interleaved.
fn in_process(files: &[PathBuf], runs: usize) -> [(Vec<f64>, Vec<f64>); 2] {
    let mut times: [(Vec<f64>, Vec<f64>); 2] = Default::default();
    for _ in 0..runs {
        for (reader, (wall, cpu)) in [MeshReader::Fast, MeshReader::General].into_iter().zip(&mut times) {
            let (t, c) = (Instant::now(), cpu_ms());
            for f in files {
                load_mesh_with(f, DEFAULT_WELD_TOLERANCE, reader).expect("mesh");
            }
            cpu.push(cpu_ms() - c);
            wall.push(ms(t));
        }
    }
    times
}

/// The loading time `dina itf` prints (ms).
fn itf_load(bin: &str, anchor: &Path, source: &Path, extra: &[&str]) -> f64 {
    let out = Command::new(bin)
        .arg("itf")
        .arg("--anchor")
        .arg(anchor)
        .arg("--source")
        .arg(source)
        .args(extra)
        .output()
        .expect("run dina");
    assert!(out.status.success(), "{bin}: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| l.split("timings: load ").nth(1))
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .expect("a loading time in dina itf's output")
}

/// The banana as an ASCII PLY and a binary STL (written to the temporary folder), and the time
/// (ms, wall and CPU, medians of 15) to load and check each with dina's readers and with the
/// general ones (the same for STL).
fn other_formats(banana: &Path) {
    let mesh = load_mesh_with(banana, DEFAULT_WELD_TOLERANCE, MeshReader::Fast).expect("banana").mesh;
    let dir = std::env::temp_dir();
    let ply = dir.join("dina-bench-banana.ply");
    std::fs::write(&ply, dina::mesh::write::ply_text(&mesh, "the YCB banana")).expect("write PLY");
    // Binary STL: an 80-byte header, the triangle count, then per triangle a normal, its three
    // corners (f32) and two attribute bytes.
    let mut stl = vec![0u8; 80];
    stl.extend((mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        stl.extend([0f32; 3].iter().flat_map(|x| x.to_le_bytes()));
        for &v in t {
            let p = mesh.vertices[v as usize];
            stl.extend([p.x, p.y, p.z].iter().flat_map(|&x| (x as f32).to_le_bytes()));
        }
        stl.extend([0u8; 2]);
    }
    let stl_path = dir.join("dina-bench-banana.stl");
    std::fs::write(&stl_path, stl).expect("write STL");
    for (name, path) in [("ASCII PLY", &ply), ("binary STL", &stl_path)] {
        let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0) as f64 / 1e3;
        let mut times: [(Vec<f64>, Vec<f64>); 2] = Default::default();
        for run in 0..17 {
            for (reader, (wall, cpu)) in [MeshReader::Fast, MeshReader::General].into_iter().zip(&mut times) {
                let (t, c) = (Instant::now(), cpu_ms());
                load_mesh_with(path, DEFAULT_WELD_TOLERANCE, reader).expect("mesh");
                if run >= 2 {
                    cpu.push(cpu_ms() - c);
                    wall.push(ms(t));
                }
            }
        }
        let [(fast, fast_cpu), (general, general_cpu)] = times;
        println!(
            "in process, the banana as {name} ({size:.0} kB): dina's readers {:.1} ms ({:.1} ms of CPU), the general ones (ply-rs, stl_io) {:.1} ms ({:.1} ms of CPU) (medians of 15, interleaved)",
            median(fast),
            median(fast_cpu),
            median(general),
            median(general_cpu)
        );
    }
}

fn main() {
    let Some(data) = common::shared_data() else { return };
    let ycb = data.join("objects/ycb");
    let (drill, banana) = (ycb.join("035_power_drill.obj"), ycb.join("011_banana.obj"));
    let files = [drill.clone(), banana.clone()];
    in_process(&files, 2); // warm the page cache and the allocator
    let [(fast, fast_cpu), (general, general_cpu)] = in_process(&files, 15);
    println!(
        "in process, power drill + banana (2 x 520 kB OBJ) one after the other: dina's reader {:.1} ms ({:.1} ms of CPU), tobj {:.1} ms ({:.1} ms of CPU) (medians of 15) [target < 15 ms]",
        median(fast),
        median(fast_cpu),
        median(general),
        median(general_cpu)
    );
    other_formats(&banana);
    let new = env!("CARGO_BIN_EXE_dina").to_string();
    let baseline = std::env::var("DINA_BASELINE_BIN").ok().filter(|b| Path::new(b).is_file());
    let (mut new_ms, mut old_ms) = (Vec::new(), Vec::new());
    for _ in 0..7 {
        new_ms.push(itf_load(&new, &drill, &banana, &[]));
        if let Some(b) = &baseline {
            old_ms.push(itf_load(b, &drill, &banana, &[]));
        }
    }
    print!("dina itf, power drill + banana: load {:.1} ms", median(new_ms));
    match &baseline {
        Some(_) => println!("; baseline {:.1} ms (medians of 7, interleaved) [target < 15 ms]", median(old_ms)),
        None => println!(" (DINA_BASELINE_BIN not set: this binary only) [target < 15 ms]"),
    }
    if std::env::var_os("DINA_BENCH_LARGE").is_none() {
        println!("DINA_BENCH_LARGE not set: the 4.2M-triangle target skipped");
        return;
    }
    let big = std::env::temp_dir().join("dina-bench-banana-4.2M.obj");
    if !big.is_file() {
        let mesh = common::subdivided(load_mesh_with(&banana, 0.0, MeshReader::Fast).expect("banana").mesh, 4);
        let mut text = String::with_capacity(mesh.vertices.len() * 36 + mesh.triangles.len() * 26);
        for p in &mesh.vertices {
            writeln!(text, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z).unwrap();
        }
        for [a, b, c] in &mesh.triangles {
            writeln!(text, "f {} {} {}", a + 1, b + 1, c + 1).unwrap();
        }
        std::fs::write(&big, text).expect("write the subdivided banana");
    }
    let size = std::fs::metadata(&big).map(|m| m.len()).unwrap_or(0) as f64 / 1e6;
    let t = Instant::now();
    let loaded = load_mesh_with(&big, DEFAULT_WELD_TOLERANCE, MeshReader::Fast).expect("big");
    let fast = ms(t);
    let t = Instant::now();
    load_mesh_with(&big, DEFAULT_WELD_TOLERANCE, MeshReader::General).expect("big");
    let general = ms(t);
    print!(
        "banana subdivided ({} triangles, {size:.0} MB OBJ), in process: dina's reader {:.2} s, tobj {:.2} s",
        loaded.mesh.triangles.len(),
        fast / 1e3,
        general / 1e3
    );
    match &baseline {
        Some(b) => {
            let old = itf_load(b, &big, &banana, &["--samples", "50"]);
            let new = itf_load(&new, &big, &banana, &["--samples", "50"]);
            println!(
                "; dina itf load {:.2} s, baseline {:.2} s (one run each) [trimesh: 13.2 s]",
                new / 1e3,
                old / 1e3
            );
        }
        None => println!(" [trimesh: 13.2 s]"),
    }
}
