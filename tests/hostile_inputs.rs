//! Hostile input, second round: meshes and keypoints a user can get wrong, each case through the
//! binary, as a user would meet it (`DINA_TEST_BIN` runs them against another `dina` binary).

mod common;

use common::binary::{dina, dina_within, fails, text, write};
use common::scratch;
use dina::geometry::{Point3, Vector3};
use dina::hand::keypoints::{in_order, keypoints, tip_vertices, KeypointOrder};
use std::path::Path;

const TETRA: &str = "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";
const TETRA_PLY: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n0.05 0 0\n0 0.05 0\n0 0 0.05\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
const TETRA_STL: &str = "solid t\nfacet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 0.05 0\nvertex 0.05 0 0\nendloop\nendfacet\nfacet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 0.05 0 0\nvertex 0 0 0.05\nendloop\nendfacet\nfacet normal 1 1 1\nouter loop\nvertex 0.05 0 0\nvertex 0 0.05 0\nvertex 0 0 0.05\nendloop\nendfacet\nfacet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 0.05\nvertex 0 0.05 0\nendloop\nendfacet\nendsolid t\n";
const RIGID_DEMO: &str = "[anchor]\nmesh = \"builtin:rack\"\n[source]\nmesh = \"builtin:mug\"\n[interface]\nsamples = 300\n[rina]\nrestarts = 1\niterations = 5\n";

/// `dina itf` of `anchor` against a good tetrahedron: its output and stderr.
fn itf(dir: &Path, anchor: &str) -> (std::process::Output, String) {
    let good = write(dir, "good.obj", TETRA);
    let out =
        dina(&["itf", "--anchor", anchor, "--source", &good, "--source-transform", &shifted(0.2), "--samples", "60"]);
    let err = text(&out).1;
    (out, err)
}

/// The summary's line about the anchor.
fn anchor_line(out: &std::process::Output) -> String {
    text(out).0.lines().find(|l| l.contains("anchor (O_a)")).unwrap_or_default().to_string()
}

/// A translation along x, as the 16 numbers of a transform flag.
fn shifted(x: f64) -> String {
    format!("1 0 0 {x} 0 1 0 0 0 0 1 0 0 0 0 1")
}

#[test]
fn obj_errors_name_their_line_and_continuations_are_read() {
    let d = scratch("obj-lines");
    let bad_vertex = write(&d, "v.obj", &TETRA.replacen("v 0 0.05 0", "v 0 0.05 zero", 1));
    fails(&["itf", "--anchor", &bad_vertex, "--source", &bad_vertex], &["v.obj", "line 3", "not a number"]);
    let bad_face = write(&d, "f.obj", &TETRA.replacen("f 2 3 4", "f 2 3 four", 1));
    fails(&["itf", "--anchor", &bad_face, "--source", &bad_face], &["f.obj", "line 7", "face index"]);
    for (name, face, expect) in [
        ("far.obj", "f 2 3 9", "beyond the file's 4 vertices"),
        ("uv.obj", "f 2 3/abc 4", "texture or normal index"),
        ("big.obj", "f 2 3 99999999999999999999999", "too large"),
    ] {
        let file = write(&d, name, &TETRA.replacen("f 2 3 4", face, 1));
        fails(&["itf", "--anchor", &file, "--source", &file], &[name, "line 7", expect]);
    }
    let bad_normal = write(&d, "vn.obj", &format!("{TETRA}vn 0 0 one\n"));
    fails(&["itf", "--anchor", &bad_normal, "--source", &bad_normal], &["vn.obj", "line 9", "'vn'"]);
    // `\` goes on on the next line (the OBJ specification): a legal file.
    let continued = write(
        &d,
        "cont.obj",
        &TETRA.replacen("f 1 3 2\n", "f 1 \\\n 3 2\n", 1).replacen("v 0 0 0.05", "v 0 \\\n0 0.05", 1),
    );
    let (out, err) = itf(&d, &continued);
    assert!(out.status.success(), "{err}");
    assert!(anchor_line(&out).contains("(4 vertices, 4 triangles)"), "{}", text(&out).0);
}

#[test]
fn faces_of_two_vertices_are_warned_about_and_a_file_of_them_refused() {
    let d = scratch("short-faces");
    let some = write(&d, "some.obj", &format!("{TETRA}f 1 2\nf 3 4\n"));
    let (out, err) = itf(&d, &some);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("some.obj") && err.contains("2 'f' records with fewer than 3 vertices (the first at line 9)"),
        "{err}"
    );
    let only = write(&d, "only.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\nf 2 3\n");
    fails(
        &["itf", "--anchor", &only, "--source", &some],
        &["only.obj", "3 vertices but no face with 3 or more", "line 4"],
    );
    let points = write(&d, "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    fails(&["itf", "--anchor", &points, "--source", &some], &["points.obj", "no faces (3 vertices"]);
}

#[test]
fn compressed_empty_and_directory_meshes_are_named_for_what_they_are() {
    let d = scratch("compressed");
    let good = write(&d, "good.obj", TETRA);
    for (name, magic, format) in [
        ("a.obj.gz", &[0x1f, 0x8b, 8, 0][..], "gzip"),
        ("b.obj", &[0x1f, 0x8b, 8, 0][..], "gzip"),
        ("c.zip", b"PK\x03\x04rest", "zip"),
        ("d.ply", &[0xfd, b'7', b'z', b'X', b'Z', 0, 1][..], "xz"),
        ("e.obj.zst", &[0x28, 0xb5, 0x2f, 0xfd, 0][..], "zstd"),
        ("f.stl", b"BZh91AY&SY", "bzip2"),
    ] {
        let p = d.join(name);
        std::fs::write(&p, magic).unwrap();
        let p = p.display().to_string();
        fails(&["itf", "--anchor", &p, "--source", &good], &[name, &format!("{format}-compressed"), "decompress"]);
    }
    for name in ["empty.obj", "empty.ply", "empty.stl"] {
        let p = write(&d, name, "");
        fails(&["itf", "--anchor", &p, "--source", &good], &[name, "empty (0 bytes)"]);
    }
    let folder = d.join("folder.obj");
    std::fs::create_dir_all(&folder).unwrap();
    fails(&["itf", "--anchor", folder.to_str().unwrap(), "--source", &good], &["folder.obj", "directory"]);
}

#[test]
fn a_mesh_smaller_than_the_weld_tolerance_is_blamed_on_it_and_run_takes_the_flag() {
    let d = scratch("weld");
    let tiny = write(&d, "tiny.obj", &TETRA.replace("0.05", "0.0000005"));
    let err =
        fails(&["itf", "--anchor", &tiny, "--source", &tiny], &["tiny.obj", "weld tolerance", "--weld-tolerance"]);
    assert!(!err.contains("zero area"), "{err}");
    // `dina run` reads the flag and loads the demo's meshes with it.
    let demo = write(&d, "demo.toml", &RIGID_DEMO.replace("builtin:rack", "good.obj"));
    write(&d, "good.obj", TETRA);
    fails(
        &["run", &demo, "--target", "builtin:mug", "--weld-tolerance", "-1"],
        &["--weld-tolerance", "finite number >= 0"],
    );
    fails(
        &["run", &demo, "--target", "builtin:mug", "--weld-tolerance", "0.1"],
        &["good.obj", "weld tolerance (1e-1)"],
    );
    let out = dina(&["run", &demo, "--target", "builtin:mug", "--weld-tolerance", "1e-5", "--score", "none"]);
    assert!(out.status.success(), "{}", text(&out).1);
}

#[test]
fn a_missing_mesh_says_which_folder_it_was_looked_for_in() {
    let d = scratch("missing-folder");
    let sub = d.join("demos");
    std::fs::create_dir_all(&sub).unwrap();
    let demo = write(&sub, "demo.toml", &RIGID_DEMO.replace("builtin:rack", "rack.obj"));
    let err = fails(&["run", &demo, "--target", "builtin:mug"], &["rack.obj", "no such file", "that file's folder"]);
    assert!(err.contains(&format!("looked for it in {}", sub.display())), "{err}");
    // On the command line, relative to the current directory (the test's, the crate's root).
    let err =
        fails(&["itf", "--anchor", "nowhere/a.obj", "--source", "b.obj"], &["nowhere/a.obj", "current directory"]);
    let here = std::env::current_dir().unwrap().join("nowhere");
    assert!(err.contains(&here.display().to_string()), "{err}");
}

#[test]
fn a_byte_order_mark_is_accepted_in_every_text_input() {
    let d = scratch("bom");
    let bom = |t: &str| format!("\u{feff}{t}");
    let obj = write(&d, "bom.obj", &bom(TETRA));
    let transform = write(&d, "t.txt", &bom(&shifted(0.2)));
    let ply = write(&d, "bom.ply", &bom(TETRA_PLY));
    let stl = write(&d, "bom.stl", &bom(TETRA_STL));
    let out = dina(&["itf", "--anchor", &obj, "--source", &ply, "--source-transform", &transform, "--samples", "60"]);
    assert!(out.status.success(), "{}", text(&out).1);
    let out = dina(&["itf", "--anchor", &stl, "--source", &ply, "--source-transform", &transform, "--samples", "60"]);
    assert!(out.status.success(), "{}", text(&out).1);
    let demo = write(&d, "bom.toml", &bom(RIGID_DEMO));
    let out = dina(&["run", &demo, "--target", "builtin:mug", "--score", "none"]);
    assert!(out.status.success(), "{}", text(&out).1);
    let k = write(&d, "k.json", &bom(&keypoints_doc(&captured(), "mano", None)));
    let out = dina(&["fit", "--keypoints", &k, "--object", "builtin:mug", "-o", d.join("f.toml").to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out).1);
    // UTF-16 is named as such.
    let mut utf16 = vec![0xff, 0xfe];
    utf16.extend(RIGID_DEMO.encode_utf16().flat_map(|u| u.to_le_bytes()));
    std::fs::write(d.join("utf16.toml"), utf16).unwrap();
    fails(&["run", d.join("utf16.toml").to_str().unwrap()], &["utf16.toml", "UTF-16", "UTF-8"]);
}

/// The builtin hand's keypoints (`mano` order, world), bent and placed near the origin.
fn captured() -> [Point3<f64>; 21] {
    let hand = dina::hand::builtin::builtin_hand();
    let tips = tip_vertices(&hand);
    let mut theta = hand.rest_articulation();
    for (k, d) in hand.dofs.iter().enumerate() {
        theta[k] = d.lower + (d.upper - d.lower) * (0.3 + 0.2 * ((k as f64 * 1.3).cos() * 0.5 + 0.5));
    }
    let r = nalgebra::Rotation3::from_euler_angles(-0.3, 0.8, 1.4);
    keypoints(&hand, &theta, &tips).map(|p| r * p + Vector3::new(0.3, 0.0, 0.0))
}

/// A keypoints/1 file of `mano` points, written in `order`, with an optional object transform.
fn keypoints_doc(mano: &[Point3<f64>; 21], order: &str, object: Option<[[f64; 4]; 4]>) -> String {
    let points = in_order(mano, KeypointOrder::parse(order).unwrap());
    let mut doc = serde_json::json!({
        "format": "keypoints/1", "order": order, "units": "metres", "side": "right",
        "keypoints": points.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
    });
    if let Some(m) = object {
        doc["object"] = serde_json::json!({"mesh": "builtin:mug", "transform": m});
    }
    doc.to_string()
}

#[test]
fn keypoints_no_hand_could_span_are_refused_before_fitting() {
    let d = scratch("fit-huge");
    let o = d.join("out.toml");
    let o = o.to_str().unwrap();
    let good = captured();
    for (name, scale) in [("huge.json", 1e300), ("far.json", 1e8)] {
        let k = write(&d, name, &keypoints_doc(&good.map(|p| p * scale), "mano", None));
        fails(&["fit", "--keypoints", &k, "--object", "builtin:mug", "-o", o], &[name, "no hand does", "units"]);
        assert!(!Path::new(o).exists(), "{name}: no demo written");
    }
    for n in [20, 22] {
        let mut doc: serde_json::Value = serde_json::from_str(&keypoints_doc(&good, "mano", None)).unwrap();
        let mut points = doc["keypoints"].as_array().unwrap().clone();
        points.resize(n, serde_json::json!([0.0, 0.0, 0.0]));
        doc["keypoints"] = points.into();
        let k = write(&d, "count.json", &doc.to_string());
        fails(
            &["fit", "--keypoints", &k, "--object", "builtin:mug", "-o", o],
            &["count.json", &format!("{n} keypoints"), "21"],
        );
    }
}

#[test]
fn fit_says_what_is_likely_wrong_with_a_bad_capture() {
    let d = scratch("fit-diagnosis");
    let good = captured();
    let fit = |name: &str, doc: String| {
        let k = write(&d, name, &doc);
        let out =
            dina(&["fit", "--keypoints", &k, "--object", "builtin:mug", "-o", d.join("out.toml").to_str().unwrap()]);
        let (stdout, err) = text(&out);
        assert!(out.status.success(), "{name}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        (stdout, err)
    };
    let (_, err) = fit("good.json", keypoints_doc(&good, "mano", None));
    assert!(!err.contains("off on average") && !err.contains("on a line"), "{err}");
    let mirrored = good.map(|p| Point3::new(-p.x, p.y, p.z));
    let (_, err) = fit("mirrored.json", keypoints_doc(&mirrored, "mano", None));
    assert!(err.contains("mirrored.json") && err.contains("above 10 mm") && err.contains("wrong side?"), "{err}");
    // Written in the OpenPose order but said to be in MANO's.
    let openpose = in_order(&good, KeypointOrder::Openpose);
    let (_, err) = fit("order.json", keypoints_doc(&openpose, "mano", None));
    assert!(err.contains("wrong joint order?") && err.contains("\"order\": \"openpose\""), "{err}");
    let mut swapped = good;
    for (i, j) in [(1, 10), (2, 11), (3, 12), (17, 19)] {
        swapped.swap(i, j); // index and ring
    }
    let (_, err) = fit("swapped.json", keypoints_doc(&swapped, "mano", None));
    assert!(err.contains("digits swapped?") && err.contains("index and ring"), "{err}");
    let line: [Point3<f64>; 21] = std::array::from_fn(|i| Point3::new(0.3 + 0.01 * i as f64, 0.0, 0.0));
    let (_, err) = fit("line.json", keypoints_doc(&line, "mano", None));
    assert!(err.contains("lie nearly on a line"), "{err}");
    // The object centred on the palm: the hand is inside it.
    let palm = dina::hand::fit::palm_centre(&good);
    let at = [[1.0, 0.0, 0.0, palm.x], [0.0, 1.0, 0.0, palm.y], [0.0, 0.0, 1.0, palm.z], [0.0, 0.0, 0.0, 1.0]];
    let k = write(&d, "inside.json", &keypoints_doc(&good, "mano", Some(at)));
    let out = dina(&["fit", "--keypoints", &k, "-o", d.join("out.toml").to_str().unwrap()]);
    let err = text(&out).1;
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("cm^3 inside builtin:mug") && err.contains("above 10 cm^3") && err.contains("transform"),
        "{err}"
    );
}

#[test]
fn interpenetration_is_warned_about_by_itf_and_by_an_unscored_run() {
    let d = scratch("overlap-itf");
    let a = write(&d, "a.obj", TETRA);
    let out = dina(&["itf", "--anchor", &a, "--source", &a, "--source-transform", &shifted(0.01), "--samples", "60"]);
    let err = text(&out).1;
    assert!(out.status.success(), "{err}");
    assert!(err.contains("interpenetrate") && err.contains("cm^3 of the source is inside the anchor"), "{err}");
    let out = dina(&["itf", "--anchor", &a, "--source", &a, "--source-transform", &shifted(0.2), "--samples", "60"]);
    assert!(!text(&out).1.contains("interpenetrate"), "{}", text(&out).1);
    // The mug moved into the rack's post, run without scoring.
    let into = write(&d, "into.toml", RIGID_DEMO);
    let out = dina(&["run", &into, "--target", "builtin:mug", "--score", "none"]);
    let err = text(&out).1;
    assert!(out.status.success(), "{err}");
    assert!(err.contains("into.toml") && err.contains("interpenetrate"), "{err}");
}

#[test]
fn an_unreadable_demo_in_a_library_is_ranked_last() {
    let d = scratch("library-unreadable");
    let good = write(&d, "a_good.toml", RIGID_DEMO);
    let bad = write(&d, "b_bad.toml", "[anchor]\nmesh = 3\n");
    let json = d.join("ranking.json");
    let out = dina_within(
        &[
            "run",
            "--demos",
            &format!("{bad},{good}"),
            "--target",
            "builtin:mug",
            "--score",
            "none",
            "--output",
            json.to_str().unwrap(),
        ],
        300,
    );
    let (stdout, err) = text(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("b_bad.toml") && err.contains("ranked last"), "{err}");
    assert!(stdout.contains("| 2 | b_bad | failed:"), "{stdout}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["winner"], good.as_str());
    assert!(v["ranking"][1]["error"].as_str().unwrap().contains("b_bad.toml"), "{}", v["ranking"]);
}

#[test]
fn sweep_obj_forms_nan_vertices_and_identical_vertices() {
    let d = scratch("sweep");
    // Negative (relative) indices and v/vt/vn forms, with and without texture coordinates.
    let negative = write(
        &d,
        "neg.obj",
        "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf -4 -2 -3\nf -4 -3 -1\nf -3 -2 -1\nf -4 -1 -2\n",
    );
    let (out, err) = itf(&d, &negative);
    assert!(out.status.success(), "{err}");
    let slashes = write(
        &d,
        "slash.obj",
        &format!(
            "{}vt 0 0\nvn 0 0 1\n{}",
            &TETRA[..TETRA.find('f').unwrap()],
            "f 1/1/1 3/1/1 2/1/1\nf 1//1 2//1 4//1\nf 2/1 3/1 4/1\nf 1 4 3\n"
        ),
    );
    let (out, err) = itf(&d, &slashes);
    assert!(out.status.success(), "{err}");
    assert!(anchor_line(&out).contains("(4 vertices, 4 triangles)"), "{}", text(&out).0);
    let nan = write(&d, "nan.obj", &TETRA.replacen("v 0.05 0 0", "v nan 0 0", 1));
    fails(&["itf", "--anchor", &nan, "--source", &nan], &["nan.obj", "line 2: vertex 2", "NaN"]);
    // A hundred thousand copies of one point, with faces between them: no surface.
    let mut same = "v 0.01 0.02 0.03\n".repeat(100_000);
    same.push_str("f 1 2 3\nf 4 5 6\n");
    let same = write(&d, "same.obj", &same);
    let out = dina_within(&["itf", "--anchor", &same, "--source", &negative], 60);
    let err = text(&out).1;
    assert!(!out.status.success() && !err.contains("panicked"), "{err}");
    assert!(err.contains("same.obj") && err.contains("vertices are at one point"), "{err}");
}
