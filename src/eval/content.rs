//! What an evaluation job is, by content: its demo (settings and the bytes of every file it
//! names), its target's bytes, the scale, seed and variant. A job's key is the SHA-256 of
//! these, so a results file keeps a job's result exactly as long as its inputs are unchanged,
//! wherever its pair sits in the manifest; the target's random pose is drawn from the target's
//! content and the seed, so a reordered manifest runs the same jobs.

use crate::demo::bundle::Bundle;
use crate::demo::{Demo, MeshSource};
use crate::geometry::Matrix4;
use sha2::{Digest as _, Sha256};
use std::path::PathBuf;

pub type Digest = [u8; 32];

/// The format of the keys: a change of what a job's result depends on changes it.
const KEY_FORMAT: &[u8] = b"dina-eval-job/2";

/// Feeds `bytes` with its length first, so that no two lists of fields hash alike.
fn field(h: &mut Sha256, bytes: &[u8]) {
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(bytes);
}

/// Why an input's content could not be hashed. Errors' texts are in the messages, so they are
/// not also their `source()` (the command line prints sources after an error).
#[derive(Debug, thiserror::Error)]
pub enum DigestError {
    /// The demo's files could not be packed; the message is the replay plan's, in words
    /// that speak of no recording.
    #[error("{0}")]
    Pack(String),
    #[error("{0}")]
    Settings(serde_json::Error),
    #[error("{}: cannot read ({error})", .path.display())]
    Unreadable { path: PathBuf, error: std::io::Error },
    #[error("{name}: a mesh in memory has no file to evaluate")]
    InMemory { name: String },
    #[error("{}: cannot read its buffer file {} ({error})", .path.display(), .file.display())]
    Companion { path: PathBuf, file: PathBuf, error: std::io::Error },
}

/// The demo's settings and the bytes of every file it names (meshes, hand model and its mesh),
/// read as a recording's replay plan packs them; not where the demo file lies.
pub fn demo_digest(demo: &Demo) -> Result<Digest, DigestError> {
    // The replay plan's own step lists a demo's files; its target is the demo's source (any
    // object would do, it is left out of the hash).
    // Its messages speak of recordings, which an evaluation does not make.
    let mut plan =
        Bundle::pack(demo, &demo.source, "", crate::mesh::load::DEFAULT_WELD_TOLERANCE, "dina").map_err(|e| {
            DigestError::Pack(e.to_string().replace("cannot read it to store in the recording", "cannot read it"))
        })?;
    plan.demo.path = PathBuf::new();
    let mut h = Sha256::new();
    field(&mut h, serde_json::to_string(&plan.demo).map_err(DigestError::Settings)?.as_bytes());
    for (name, data) in &plan.files {
        if !name.starts_with("target.") {
            field(&mut h, name.as_bytes());
            field(&mut h, data.as_bytes());
        }
    }
    Ok(h.finalize().into())
}

/// A target's content: a built-in's name, or a file's bytes.
pub fn target_digest(target: &MeshSource) -> Result<Digest, DigestError> {
    let mut h = Sha256::new();
    match target {
        MeshSource::Builtin(name) => field(&mut h, format!("builtin:{name}").as_bytes()),
        MeshSource::File(path) => {
            let bytes = std::fs::read(path).map_err(|error| DigestError::Unreadable { path: path.clone(), error })?;
            field(&mut h, b"file");
            field(&mut h, &bytes);
            companions(&mut h, path)?;
        }
        MeshSource::Memory { name, .. } => return Err(DigestError::InMemory { name: name.clone() }),
    }
    Ok(h.finalize().into())
}

/// The bytes of the files a mesh file is read from besides itself (a `.gltf`'s buffers).
fn companions(h: &mut Sha256, path: &std::path::Path) -> Result<(), DigestError> {
    for file in crate::mesh::load::companion_files(path) {
        let bytes = std::fs::read(&file).map_err(|error| DigestError::Companion {
            path: path.to_path_buf(),
            file: file.clone(),
            error,
        })?;
        field(h, &bytes);
    }
    Ok(())
}

fn hex(d: &Digest) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// The key of a pair's job.
pub fn pair_key(demo: &Digest, target: &Digest, scale: Option<f64>, seed: u64, variant: &str) -> String {
    let mut h = Sha256::new();
    field(&mut h, KEY_FORMAT);
    field(&mut h, b"pair");
    field(&mut h, demo);
    field(&mut h, target);
    field(&mut h, &scale.unwrap_or(1.0).to_bits().to_le_bytes());
    field(&mut h, &seed.to_le_bytes());
    field(&mut h, variant.as_bytes());
    hex(&h.finalize().into())
}

/// The key of a library job: its demos (those left after leaving out the target's own, in
/// order), target, scale, seed and variant name.
pub fn library_key(demos: &[Digest], target: &Digest, scale: Option<f64>, seed: u64, variant: &str) -> String {
    let mut h = Sha256::new();
    field(&mut h, KEY_FORMAT);
    field(&mut h, b"library");
    field(&mut h, &(demos.len() as u64).to_le_bytes());
    for d in demos {
        field(&mut h, d);
    }
    field(&mut h, target);
    field(&mut h, &scale.unwrap_or(1.0).to_bits().to_le_bytes());
    field(&mut h, &seed.to_le_bytes());
    field(&mut h, variant.as_bytes());
    hex(&h.finalize().into())
}

/// The target's random pose for a seed: a uniform rotation and a move of up to 10 cm along each
/// axis, drawn from the seed and the target's content (so every demo meets a target in the
/// same poses, and a pair's place in the manifest does not matter), then scaled by `scale`.
pub fn target_pose(target: &Digest, scale: Option<f64>, seed: u64) -> Matrix4<f64> {
    let stream = Sha256::new().chain_update(b"dina eval target pose").chain_update(target).finalize();
    let stream = u64::from_le_bytes(stream[..8].try_into().unwrap_or_default());
    let mut rng = crate::sampling::rng(seed, stream);
    let r = crate::geometry::pose::uniform_rotation(&mut rng);
    let t = nalgebra::Vector3::from_fn(|_, _| 0.2 * (rand::Rng::random::<f64>(&mut rng) - 0.5));
    let pose = nalgebra::Isometry3::from_parts(t.into(), r).to_homogeneous();
    pose * Matrix4::new_scaling(scale.unwrap_or(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo_in(dir: &std::path::Path, mesh: &str) -> Demo {
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(dir.join("peg.obj"), mesh).unwrap();
        let text = "[anchor]\nmesh = \"peg.obj\"\n[source]\nmesh = \"builtin:mug\"\n";
        std::fs::write(dir.join("d.toml"), text).unwrap();
        Demo::load(&dir.join("d.toml")).unwrap()
    }

    const TETRA: &str = "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";

    /// A demo's digest follows its files' bytes and its settings, not where it lies.
    #[test]
    fn a_demo_digest_covers_its_files_and_settings_not_its_place() {
        let root = std::env::temp_dir().join(format!("dina-eval-content-{}", std::process::id()));
        let a = demo_digest(&demo_in(&root.join("a"), TETRA)).unwrap();
        assert_eq!(a, demo_digest(&demo_in(&root.join("b"), TETRA)).unwrap(), "the same files elsewhere");
        let moved = TETRA.replace("0.05 0 0\n", "0.06 0 0\n");
        assert_ne!(a, demo_digest(&demo_in(&root.join("c"), &moved)).unwrap(), "a mesh file edited");
        let mut other = demo_in(&root.join("d"), TETRA);
        other.rina.restarts += 1;
        assert_ne!(a, demo_digest(&other).unwrap(), "a setting changed");
        std::fs::remove_file(root.join("d/peg.obj")).unwrap();
        let err = demo_digest(&other).unwrap_err().to_string();
        assert!(err.contains("peg.obj"), "{err}");
        let _ = std::fs::remove_dir_all(&root);
    }

    /// A `.gltf` target's digest covers its buffer file, where its geometry is.
    #[test]
    fn a_gltf_target_digest_covers_its_buffer_file() {
        let dir = std::env::temp_dir().join(format!("dina-eval-gltf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let gltf = dir.join("t.gltf");
        std::fs::write(&gltf, r#"{"asset": {"version": "2.0"}, "buffers": [{"uri": "t.bin", "byteLength": 4}]}"#)
            .unwrap();
        std::fs::write(dir.join("t.bin"), [0u8; 4]).unwrap();
        let target = MeshSource::File(gltf);
        let a = target_digest(&target).unwrap();
        std::fs::write(dir.join("t.bin"), [1u8; 4]).unwrap();
        assert_ne!(a, target_digest(&target).unwrap());
        std::fs::remove_file(dir.join("t.bin")).unwrap();
        assert!(target_digest(&target).unwrap_err().to_string().contains("t.bin"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn every_part_of_a_job_changes_its_key() {
        let (d, t) = ([1u8; 32], [2u8; 32]);
        let key = pair_key(&d, &t, None, 0, "dina");
        assert_eq!(key, pair_key(&d, &t, Some(1.0), 0, "dina"), "no scale is a scale of 1");
        for other in [
            pair_key(&[3u8; 32], &t, None, 0, "dina"),
            pair_key(&d, &[3u8; 32], None, 0, "dina"),
            pair_key(&d, &t, Some(0.8), 0, "dina"),
            pair_key(&d, &t, None, 1, "dina"),
            pair_key(&d, &t, None, 0, "rina"),
            library_key(&[d], &t, None, 0, "dina"),
        ] {
            assert_ne!(key, other);
        }
        assert_ne!(library_key(&[d, t], &t, None, 0, "library"), library_key(&[t, d], &t, None, 0, "library"));
        assert_eq!(key.len(), 64);
    }

    #[test]
    fn a_target_pose_follows_the_target_and_the_seed() {
        let (a, b) = (target_digest(&MeshSource::Builtin("mug".into())).unwrap(), [9u8; 32]);
        let pose = target_pose(&a, None, 0);
        assert_eq!(pose, target_pose(&a, None, 0));
        assert_ne!(pose, target_pose(&a, None, 1));
        assert_ne!(pose, target_pose(&b, None, 0));
        let r = pose.fixed_view::<3, 3>(0, 0);
        assert!((r.transpose() * r - nalgebra::Matrix3::identity()).abs().max() < 1e-12, "a rotation");
        assert!(pose.fixed_view::<3, 1>(0, 3).iter().all(|t| t.abs() <= 0.1));
        let scaled = target_pose(&a, Some(0.5), 0);
        assert!((scaled.fixed_view::<3, 3>(0, 0) - r * 0.5).abs().max() < 1e-15);
    }
}
