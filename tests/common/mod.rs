//! Helpers shared by the tests and benchmarks that read `../shared/data`.
#![allow(dead_code)]

use std::path::PathBuf;

#[cfg(feature = "viewer")]
pub mod binary;

/// The repository's root, found at run time (cargo runs tests and benches from it), so that a
/// build reused from another checkout still reads this checkout's `../shared`.
pub fn root() -> PathBuf {
    std::env::current_dir().expect("current directory")
}

/// `../shared/data`, or `None` (saying so) when it is absent. With `DINA_REQUIRE_DATA=1` (CI
/// sets it) an absent folder is a failure, not a skip.
pub fn shared_data() -> Option<PathBuf> {
    let dir = root().join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("DINA_REQUIRE_DATA").is_some() {
        panic!("{} is absent and DINA_REQUIRE_DATA is set", dir.display());
    }
    eprintln!("SKIPPED: {} is absent; this test needs the shared data beside the repository", dir.display());
    None
}

/// The benchmarks' target pose (a turn and a 30 cm move), row-major.
pub const BENCH_TARGET_TRANSFORM: &str = "0.36 -0.48 0.8 0.3  0.8 0.6 0.0 -0.1  -0.48 0.64 0.6 0.2  0 0 0 1";

/// The median of some timings.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A benchmark target (`builtin:NAME` or a mesh file) in [`BENCH_TARGET_TRANSFORM`]'s pose.
pub fn bench_target(target: &str) -> dina::mesh::Mesh {
    let t = dina::geometry::transform::parse_matrix4(BENCH_TARGET_TRANSFORM).expect("transform");
    match target.strip_prefix("builtin:") {
        Some(n) => dina::builtin::by_name(n).expect("builtin"),
        None => dina::mesh::load::load_mesh(std::path::Path::new(target), 1e-6).expect("target").mesh,
    }
    .transformed(&t)
}

/// The generalised winding number of `mesh` at `p` (Van Oosterom and Strackee's solid angle of
/// each triangle, summed, over 4 pi): 1 inside a closed outward surface, 0 outside. A brute-force
/// inside test, independent of dina's own.
pub fn winding_number(mesh: &dina::mesh::Mesh, p: &dina::geometry::Point3<f64>) -> f64 {
    let mut total = 0.0;
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t).map(|v| v - p);
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let det = a.dot(&b.cross(&c));
        let den = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
        total += 2.0 * det.atan2(den);
    }
    total / (4.0 * std::f64::consts::PI)
}

/// A fresh scratch folder for one test (emptied if a previous run left it).
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dina-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `pose` with its parameter `k` moved by `step`: a rotation or translation step (k < 6, as
/// `RigidPose::retract` takes them) or a dof, for finite differences of articulated gradients.
pub fn nudged(
    pose: &dina::objective::articulated::HandPose,
    k: usize,
    step: f64,
) -> dina::objective::articulated::HandPose {
    use dina::geometry::Vector3;
    let mut p = pose.clone();
    if k < 6 {
        let mut d = [0.0; 6];
        d[k] = step;
        p.rigid = p.rigid.retract(&Vector3::new(d[0], d[1], d[2]), &Vector3::new(d[3], d[4], d[5]));
    } else {
        p.articulation[k - 6] += step;
    }
    p
}

/// The paper benches' pairs: the realistic benchmark's hand pairs whose target is not the demo's
/// own object, unscaled, every fourth of them (13 pairs), as (demo, target) paths.
pub fn paper_bench_pairs(root: &std::path::Path) -> Vec<(PathBuf, PathBuf)> {
    let manifest = root.join("docs/benchmark-realistic.toml");
    let text = std::fs::read_to_string(&manifest).expect("the realistic benchmark's manifest");
    let doc: toml::Table = text.parse().expect("a TOML manifest");
    let dir = manifest.parent().expect("a folder");
    let pairs = doc.get("pair").and_then(|p| p.as_array()).cloned().unwrap_or_default();
    pairs
        .iter()
        .filter(|p| p.get("scale").is_none())
        .filter_map(|p| {
            let demo = dir.join(p.get("demo")?.as_str()?);
            let target = dir.join(p.get("target")?.as_str()?);
            let source = dina::demo::Demo::load(&demo).ok()?.source.mesh.name();
            let own = std::path::Path::new(&source).file_name() == target.file_name();
            (!own).then_some((demo, target))
        })
        .step_by(4)
        .collect()
}

/// `mesh` with every triangle cut into 4 at its edges' midpoints, `levels` times.
pub fn subdivided(mut mesh: dina::mesh::Mesh, levels: usize) -> dina::mesh::Mesh {
    for _ in 0..levels {
        let mut mid: std::collections::HashMap<(u32, u32), u32> =
            std::collections::HashMap::with_capacity(mesh.triangles.len() * 3 / 2);
        let mut triangles = Vec::with_capacity(mesh.triangles.len() * 4);
        for t in 0..mesh.triangles.len() {
            let [a, b, c] = mesh.triangles[t];
            let mut m = |u: u32, v: u32| {
                *mid.entry((u.min(v), u.max(v))).or_insert_with(|| {
                    let p = nalgebra::center(&mesh.vertices[u as usize], &mesh.vertices[v as usize]);
                    mesh.vertices.push(p);
                    mesh.vertices.len() as u32 - 1
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            triangles.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        mesh.triangles = triangles;
    }
    mesh
}
