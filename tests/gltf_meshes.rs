//! glTF 2.0 meshes through the binary, as a user meets them: a HOT3D object model (`.glb`) as
//! `dina run`'s target, a `.gltf` with its buffer beside it as an anchor, and files dina must
//! refuse (a line primitive, a `.glb` cut short) refused with a message and the usual exit
//! code, never a panic (`DINA_TEST_BIN` runs them against another `dina` binary).

mod common;

use base64::Engine as _;
use common::binary::{dina, text};
use common::scratch;
use serde_json::{json, Value};

/// The HOT3D mouse's object model, in `../shared/data`.
const MOUSE: &str = "captured/hot3d/object_library/265826671143948.glb";

/// A quick `dina run` of the built-in demo (the built-in hand on a can) on `target`.
fn quick_run(target: &str) -> std::process::Output {
    dina(&["run", "--target", target, "--restarts", "1", "--iterations", "5", "--score", "none", "--ibs-every", "0"])
}

/// A 5 cm tetrahedron with outward faces (indexed, u16) and, when `line`, a line primitive
/// beside it in the same mesh: the buffer's bytes and a document for it, the buffer at `uri`
/// (none: a .glb's binary chunk).
fn tetra(line: bool, uri: Option<&str>) -> (Vec<u8>, Value) {
    let mut bin = Vec::new();
    for p in [[0.0f32, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.05]] {
        p.iter().for_each(|c| bin.extend(c.to_le_bytes()));
    }
    for i in [0u16, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2] {
        bin.extend(i.to_le_bytes());
    }
    let mut primitives = vec![json!({"attributes": {"POSITION": 0}, "indices": 1})];
    if line {
        primitives.push(json!({"attributes": {"POSITION": 0}, "mode": 1}));
    }
    let mut buffer = json!({"byteLength": bin.len()});
    if let Some(uri) = uri {
        buffer["uri"] = json!(uri);
    }
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"translation": [0.0, 0.0, 0.1], "mesh": 0}],
        "meshes": [{"name": "wire", "primitives": primitives}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [0.05, 0.05, 0.05]},
            {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}
        ],
        "bufferViews": [{"buffer": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
        "buffers": [buffer]
    });
    (bin, doc)
}

/// A binary glTF of `doc` and `bin`, chunks padded to 4 bytes.
fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let pad = |mut b: Vec<u8>, with: u8| {
        while !b.len().is_multiple_of(4) {
            b.push(with);
        }
        b
    };
    let (json, bin) = (pad(serde_json::to_vec(doc).unwrap(), b' '), pad(bin.to_vec(), 0));
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((28 + json.len() + bin.len()) as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}

/// A refusal with the normal error exit code (1, not a panic's 101), and its stderr.
fn refused(out: &std::process::Output, what: &str) -> String {
    let (_, err) = text(out);
    assert_eq!(out.status.code(), Some(1), "{what}: should fail with exit code 1:\n{err}");
    assert!(!err.contains("panicked"), "{what}: panicked:\n{err}");
    err
}

#[test]
fn a_hot3d_glb_is_a_target_for_dina_run() {
    let Some(data) = common::shared_data() else { return };
    let mouse = data.join(MOUSE);
    let target = mouse.to_str().unwrap();
    let out = quick_run(target);
    let (stdout, err) = text(&out);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(stdout.contains(&format!("- target: {target}")), "the report should name the target:\n{stdout}");
    // The mouse is about 11 cm long (metres, as glTF says; the file's nodes scale millimetres
    // by 0.001): no unit warning.
    assert!(!err.contains("millimetres"), "{err}");
}

/// Every HOT3D object model in the shared data loads in metres with outward faces, and the mouse
/// is closed (the inside test, and so L_PEN, needs that; the keyboard's and 5462893327580's
/// surfaces are open in the files themselves, at any weld tolerance); the figures are printed.
#[test]
fn hot3d_object_models_load_closed_and_in_metres() {
    let Some(data) = common::shared_data() else { return };
    let folder = data.join("captured/hot3d/object_library");
    let mut models: Vec<_> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "glb"))
        .collect();
    models.sort();
    assert!(models.len() >= 4, "{}: {models:?}", folder.display());
    for path in models {
        let t0 = std::time::Instant::now();
        let loaded = dina::mesh::load::load_mesh(&path, dina::mesh::load::DEFAULT_WELD_TOLERANCE).unwrap();
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let mesh = &loaded.mesh;
        let (lo, hi) = mesh.bounds().unwrap();
        let (boundary, non_manifold) = dina::mesh::validate::edge_counts(mesh);
        let volume = dina::mesh::validate::signed_volume(mesh);
        eprintln!(
            "{}: {} triangles, {} vertices, {:.1} x {:.1} x {:.1} cm, {:.1} cm^3, {boundary} boundary and {non_manifold} non-manifold edges, loaded in {ms:.1} ms; warnings: {:?}",
            path.file_name().unwrap().to_string_lossy(),
            mesh.triangles.len(),
            mesh.vertices.len(),
            (hi.x - lo.x) * 100.0,
            (hi.y - lo.y) * 100.0,
            (hi.z - lo.z) * 100.0,
            volume * 1e6,
            loaded.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>()
        );
        let extent = (hi - lo).max();
        assert!((0.02..1.0).contains(&extent), "{}: {extent} m across", path.display());
        assert!(volume > 0.0, "{}: faces inward", path.display());
        if path.ends_with(MOUSE) {
            assert_eq!(boundary, 0, "{}: the mouse has holes", path.display());
            assert!((0.06..0.12).contains(&extent), "the mouse is {extent} m long");
        }
    }
}

#[test]
fn a_gltf_anchor_with_its_buffer_beside_it_is_read() {
    let d = scratch("gltf-bin");
    let (bin, doc) = tetra(false, Some("tetra.bin"));
    std::fs::write(d.join("tetra.bin"), bin).unwrap();
    let anchor = d.join("tetra.gltf");
    std::fs::write(&anchor, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    let anchor = anchor.to_str().unwrap();
    let source = "1 0 0 0.2  0 1 0 0  0 0 1 0  0 0 0 1";
    let out = dina(&["itf", "--anchor", anchor, "--source", anchor, "--source-transform", source, "--samples", "60"]);
    let (stdout, err) = text(&out);
    assert!(out.status.success(), "{err}");
    let line = stdout.lines().find(|l| l.contains("anchor (O_a)")).unwrap_or_default();
    assert!(line.contains("(4 vertices, 4 triangles)"), "{stdout}");
    // Without its buffer, the message says which file was looked for where.
    std::fs::remove_file(d.join("tetra.bin")).unwrap();
    let err = refused(&dina(&["itf", "--anchor", anchor, "--source", anchor, "--source-transform", source]), "no .bin");
    assert!(err.contains("tetra.gltf") && err.contains("'tetra.bin' is missing"), "{err}");
}

/// A recording's replay plan takes a `.gltf`'s buffer file with it: the run replays bit for bit.
#[test]
fn a_run_on_a_gltf_with_its_buffer_beside_it_replays() {
    let d = scratch("gltf-replay");
    let (bin, doc) = tetra(false, Some("tetra.bin"));
    std::fs::write(d.join("tetra.bin"), bin).unwrap();
    let target = d.join("tetra.gltf");
    std::fs::write(&target, serde_json::to_vec(&doc).unwrap()).unwrap();
    let rec = d.join("run.rrd");
    let (target, rec) = (target.to_str().unwrap(), rec.to_str().unwrap());
    let out = dina(&[
        "run",
        "--target",
        target,
        "--restarts",
        "1",
        "--iterations",
        "5",
        "--score",
        "none",
        "--ibs-every",
        "0",
        "--record",
        rec,
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    let out = dina(&["replay", rec]);
    let (stdout, err) = text(&out);
    assert!(out.status.success(), "{err}");
    assert!(stdout.contains("identical"), "{stdout}");
}

#[test]
fn a_line_primitive_target_is_refused_saying_what_to_do() {
    let d = scratch("gltf-lines");
    let (bin, _) = tetra(true, None);
    let uri =
        format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bin));
    let (_, doc) = tetra(true, Some(&uri));
    let target = d.join("wire.gltf");
    std::fs::write(&target, serde_json::to_vec(&doc).unwrap()).unwrap();
    let err = refused(&quick_run(target.to_str().unwrap()), "lines");
    for want in ["wire.gltf", "mesh 0 ('wire') primitive 1", "lines", "export the mesh as triangles"] {
        assert!(err.contains(want), "stderr should mention {want:?}:\n{err}");
    }
}

#[test]
fn a_glb_cut_short_is_refused_cleanly() {
    let d = scratch("gltf-cut");
    let (bin, doc) = tetra(false, None);
    let whole = glb(&doc, &bin);
    let mut cases = vec![("tetra", whole)];
    if let Some(data) = common::shared_data() {
        cases.push(("mouse", std::fs::read(data.join(MOUSE)).unwrap()));
    }
    for (name, bytes) in cases {
        for keep in [bytes.len() / 2, 30, 7] {
            let path = d.join(format!("{name}-{keep}.glb"));
            std::fs::write(&path, &bytes[..keep]).unwrap();
            let err = refused(&quick_run(path.to_str().unwrap()), name);
            assert!(err.contains(&format!("{name}-{keep}.glb")) && err.contains("cut short"), "{err}");
        }
    }
    // Whole, the small one is a target like any other.
    let path = d.join("whole.glb");
    let (bin, doc) = tetra(false, None);
    std::fs::write(&path, glb(&doc, &bin)).unwrap();
    let out = quick_run(path.to_str().unwrap());
    assert!(out.status.success(), "{}", text(&out).1);
}
