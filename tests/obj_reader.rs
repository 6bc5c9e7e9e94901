//! dina's own OBJ reader against tobj (the general reader it hands other files to): the same
//! meshes and warnings on the real scans of `../shared/data`, and the same clear errors, never a
//! panic, on hostile files.

mod common;

use dina::mesh::load::{load_mesh_with, MeshReader, DEFAULT_WELD_TOLERANCE};
use std::path::Path;

/// Both readers on `path`: the same mesh and warnings, or the same error.
fn both(path: &Path, tolerance: f64) -> Result<dina::mesh::load::LoadedMesh, String> {
    let fast = load_mesh_with(path, tolerance, MeshReader::Fast);
    let general = load_mesh_with(path, tolerance, MeshReader::General);
    match (fast, general) {
        (Ok(f), Ok(g)) => {
            assert_eq!(f.mesh, g.mesh, "{}", path.display());
            assert_eq!(f.warnings, g.warnings, "{}", path.display());
            Ok(f)
        }
        (Err(f), Err(g)) => {
            assert_eq!(f.to_string(), g.to_string(), "{}", path.display());
            Err(f.to_string())
        }
        (f, g) => {
            panic!("{}: dina's reader {:?}, tobj {:?}", path.display(), f.map(|m| m.mesh.triangles.len()), g.err())
        }
    }
}

#[test]
fn every_real_obj_reads_the_same_bit_for_bit() {
    let Some(data) = common::shared_data() else { return };
    let mut files = Vec::new();
    for dir in ["objects/ycb", "objects/rigid", "hands"] {
        for entry in std::fs::read_dir(data.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "obj") {
                files.push(path);
            }
        }
    }
    assert!(files.len() >= 23, "{} OBJ files", files.len());
    for f in &files {
        for tolerance in [DEFAULT_WELD_TOLERANCE, 0.0, 1e-3] {
            both(f, tolerance).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

#[test]
fn hostile_files_give_the_same_clear_errors() {
    let dir = common::scratch("obj-reader");
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let cases: Vec<(&str, String, Option<&str>)> = vec![
        // (file, text, what the error says; None: it loads)
        ("negative.obj", format!("{tri}v 0 0 1\nf -4 -3 -2\nf -4 -2 -1\n"), None),
        ("polygon.obj", format!("{tri}v 1 1 0\nv 2 1 1\nf 1 2 4 5 3\n"), None),
        ("garbage.obj", format!("{tri}hello world\n\u{0}\u{1}\nf 1 2 3\n"), None),
        ("bad-index.obj", format!("{tri}f 1 2 x\n"), Some("line 4")),
        ("bad-number.obj", "v 0 0 0\nv 1 0 zero\nv 0 1 0\nf 1 2 3\n".to_string(), Some("line 2")),
        ("zero-index.obj", format!("{tri}f 0 1 2\n"), Some("line 4")),
        ("too-far-back.obj", format!("{tri}f -4 1 2\n"), Some("line 4")),
        (
            "out-of-range.obj",
            format!("{tri}f 1 2 9\n"),
            Some("line 4: the face index 9 is beyond the file's 3 vertices"),
        ),
        ("nan.obj", format!("{tri}v nan 0 0\nf 1 2 4\n"), Some("line 4")),
        ("short.obj", format!("{tri}f 1 2\n"), Some("fewer than 3")),
        ("lines.obj", format!("{tri}l 1 2 3\n"), Some("polyline")),
        ("no-faces.obj", tri.to_string(), Some("no faces")),
        ("texcoord.obj", format!("{tri}vt 0 0\nf 1/1 2/5 3/1\n"), Some("not a valid OBJ")),
        ("huge-index.obj", format!("{tri}f 1 2 99999999999999999999999\n"), Some("line 4")),
        ("continued.obj", format!("{tri}f 1 2 \\\n 3\n"), None),
        ("w.obj", format!("{tri}v 2 2 2 2\nf 1 2 4\n"), None),
    ];
    for (name, text, error) in &cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        match (both(&path, DEFAULT_WELD_TOLERANCE), error) {
            (Ok(_), None) => {}
            (Err(e), Some(says)) => {
                assert!(e.contains(name) && e.contains(says), "{name}: {e}");
            }
            (got, _) => panic!("{name}: {:?}", got.map(|m| m.mesh.triangles.len())),
        }
    }
    let missing = dir.join("missing.obj");
    let e = both(&missing, DEFAULT_WELD_TOLERANCE).unwrap_err();
    assert!(e.contains("missing.obj") && e.contains("no such file"), "{e}");
    std::fs::write(dir.join("not-utf8.obj"), b"v 0 0 0\nv \xff 0 0\n").unwrap();
    let e = both(&dir.join("not-utf8.obj"), DEFAULT_WELD_TOLERANCE).unwrap_err();
    assert!(e.contains("not UTF-8"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
