//! Turning command-line values into checked inputs, with errors that say which flag is wrong.

use anyhow::{anyhow, Context};
use dina::geometry::{transform::parse_matrix4, Matrix4};
use dina::mesh::{load::load_mesh, Mesh};
use std::path::{Component, Path, PathBuf};

/// A 4x4 row-major transform: 16 numbers on the command line, or the path of a file holding them.
pub fn transform(flag: &str, value: Option<&str>) -> anyhow::Result<Matrix4<f64>> {
    let Some(value) = value else { return Ok(Matrix4::identity()) };
    let path = Path::new(value);
    let (text, origin) = if path.is_file() {
        (
            dina::text::read_text(path).with_context(|| format!("{flag}: cannot read {}", path.display()))?,
            format!("{flag} {}", path.display()),
        )
    } else {
        (value.to_string(), flag.to_string())
    };
    parse_matrix4(&text).map_err(|e| anyhow!("{origin}: {e}; give 16 numbers, row-major, or a file holding them"))
}

/// Files larger than this (bytes) are announced before they are read: they take seconds.
const LARGE_FILE: u64 = 16 << 20;

/// Says so when `path` is a large file, before the seconds its reading takes.
pub fn announce_large(role: &str, path: &Path) {
    if let Some(len) = std::fs::metadata(path).ok().filter(|m| m.is_file()).map(|m| m.len()).filter(|&l| l > LARGE_FILE)
    {
        eprintln!("reading {} ({role}, {:.0} MB): this takes a few seconds", path.display(), len as f64 / 1e6);
    }
}

/// Loads two meshes side by side, prints their warnings, applies their world transforms; the
/// first one's warnings and error first, as reading them one after the other gives them.
pub fn mesh_pair(
    (role_a, path_a, world_a): (&str, &Path, &Matrix4<f64>),
    (role_b, path_b, world_b): (&str, &Path, &Matrix4<f64>),
    weld_tolerance: f64,
) -> anyhow::Result<(Mesh, Mesh)> {
    announce_large(role_a, path_a);
    announce_large(role_b, path_b);
    let (a, b) = rayon::join(|| load_mesh(path_a, weld_tolerance), || load_mesh(path_b, weld_tolerance));
    let a = a?;
    print_warnings(role_a, path_a, &a.warnings);
    let b = b?;
    print_warnings(role_b, path_b, &b.warnings);
    Ok((a.mesh.transformed(world_a), b.mesh.transformed(world_b)))
}

pub fn print_warnings(role: &str, path: &Path, warnings: &[dina::mesh::validate::MeshWarning]) {
    for w in warnings {
        eprintln!("warning: {} ({role}): {w}", path.display());
    }
}

/// A `--weld-tolerance`: vertices closer than this (mesh units) are merged on loading; a finite
/// number >= 0 (0 merges only identical vertices).
pub fn weld_tolerance(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(t) if t >= 0.0 && t.is_finite() => Ok(t),
        _ => Err(format!("'{text}': the weld tolerance is a finite number >= 0 (mesh units; the default is 1e-6)")),
    }
}

/// A `--landscape` sample count; its range is checked with the other settings. A word that is
/// no number is most likely the demo file, read as the flag's value.
pub fn landscape(text: &str) -> Result<usize, String> {
    text.trim().parse::<usize>().map_err(|_| {
        format!("'{text}' is not a number of samples: --landscape takes 0 or 3 to 101, or nothing (21); put a demo file before --landscape, or write --landscape=N")
    })
}

/// A seed: a whole number from 0 to 2^64 - 1 (clap would otherwise read `-1` as a flag).
pub fn seed(text: &str) -> Result<u64, String> {
    text.trim().parse::<u64>().map_err(|_| format!("'{text}': a seed is a whole number from 0 to {}", u64::MAX))
}

/// Memory the system can give a new process now (Linux `MemAvailable`), bytes.
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb * 1024)
}

/// Says so when an IBS of `samples` points (both objects) takes seconds: about 9 microseconds
/// a sample on this kind of machine.
fn announce_ibs(samples: usize) {
    if samples > 200_000 {
        eprintln!("building the IBS of {samples} samples: about {:.0} s", samples as f64 * 9e-6);
    }
}

/// Refuses an IBS of `samples` points (both objects) that would not fit in memory, before the
/// work starts rather than being killed in the middle of it. `what` names the setting.
pub fn check_memory(what: &str, samples: usize) -> anyhow::Result<()> {
    let needed = dina::interface::memory_estimate(samples);
    announce_ibs(samples);
    if let Some(free) = available_memory().filter(|&f| needed > f) {
        anyhow::bail!(
            "{what}: an IBS of {samples} samples needs about {:.1} GB of memory and {:.1} GB is available; use fewer samples",
            needed as f64 / 1e9,
            free as f64 / 1e9
        );
    }
    Ok(())
}

/// Refuses the settings of a run of `demo` that would not fit in the memory available
/// ([`dina::demo::limits::memory_needed`]), naming the setting that needs the most; announces
/// the IBS build when it takes seconds.
pub fn check_settings_memory(demo: &dina::demo::Demo) -> anyhow::Result<()> {
    announce_ibs(demo.interface.samples.saturating_mul(2));
    let (needed, largest) = dina::demo::limits::memory_needed(demo);
    if let Some(free) = available_memory().filter(|&f| needed > f) {
        anyhow::bail!(
            "{}: {largest}: these settings need about {:.1} GB of memory and {:.1} GB is available; lower {largest}",
            demo.path.display(),
            needed as f64 / 1e9,
            free as f64 / 1e9
        );
    }
    Ok(())
}

/// `path` relative to `dir` (both made absolute), so the demo file works from anywhere.
pub fn relative_to(path: &Path, dir: &Path) -> PathBuf {
    let (Ok(p), Ok(d)) = (std::fs::canonicalize(path), std::fs::canonicalize(dir)) else { return path.into() };
    let (pc, dc): (Vec<Component>, Vec<Component>) = (p.components().collect(), d.components().collect());
    let common = pc.iter().zip(&dc).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..dc.len() {
        out.push("..");
    }
    for c in &pc[common..] {
        out.push(c);
    }
    out
}

/// How a hand or mesh given on the command line is written in a demo file in `dir`: built-in
/// names as they are, paths relative to the file.
pub fn name_in_file(s: &str, dir: &Path) -> String {
    match s {
        "builtin" => s.to_string(),
        s if s.starts_with("builtin:") => s.to_string(),
        s => relative_to(Path::new(s), dir).display().to_string(),
    }
}

/// The hand `--hand` names (`flag_value`), on `side`, unplaced and at rest: the anchor a demo
/// will hold and its model, with the loader's warnings printed.
pub fn hand_at_rest(
    hand: dina::demo::HandSource,
    side: dina::hand::Side,
    flag_value: &str,
) -> anyhow::Result<(dina::demo::HandAnchor, dina::hand::HandModel)> {
    let anchor = dina::demo::HandAnchor {
        hand,
        side: Some(side),
        transform: Matrix4::identity(),
        pose_degrees: Vec::new(),
        limits_include_pose: false,
    };
    let (model, warnings) = anchor.model()?;
    for w in warnings {
        eprintln!("warning: {flag_value}: {w}");
    }
    Ok((anchor, model))
}
