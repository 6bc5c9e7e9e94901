//! MANO model files: a file of MANO's layout (a Python 2 pickle with numpy arrays, a chumpy `Ch`
//! and a scipy sparse matrix) is made by `tests/mano/make_fake_mano.py` with stand-in classes of
//! the same module names, then read in Rust; our forward kinematics (shape, PCA pose space, pose
//! blend shapes, skinning) must match the script's independent numpy implementation of the MANO
//! formulas, the wrist must be closed, the gradients must match finite differences, and files
//! that are not MANO models get clear errors.

mod common;

use dina::geometry::{Point3, Vector3};
use dina::hand::{kinematics, mano};
use dina::mesh::validate::edge_counts;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A Python with numpy: the Rerun environment's (which has it), else python3. Looked up once
/// per test binary (the tests run in parallel, and the environment's setup is not made for
/// several at a time).
fn python() -> Option<PathBuf> {
    static PYTHON: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let mut candidates = Vec::new();
            if let Ok(out) = Command::new(common::root().join("../shared/tools/rerun-env")).output() {
                let dir = String::from_utf8_lossy(&out.stdout).trim().to_string();
                if !dir.is_empty() {
                    candidates.push(PathBuf::from(dir).join("python"));
                }
            }
            candidates.push(PathBuf::from("python3"));
            candidates
                .into_iter()
                .find(|p| Command::new(p).args(["-c", "import numpy"]).output().is_ok_and(|o| o.status.success()))
        })
        .clone()
}

/// Makes the stand-in MANO file in a scratch folder; `None` (saying why) without Python+numpy.
fn fake_mano(name: &str) -> Option<(PathBuf, serde_json::Value)> {
    let Some(py) = python() else {
        if std::env::var_os("DINA_REQUIRE_DATA").is_some() {
            panic!("no Python with numpy to make the stand-in MANO file");
        }
        eprintln!("SKIPPED: no Python with numpy to make the stand-in MANO file");
        return None;
    };
    let dir = std::env::temp_dir().join(format!("dina-mano-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(py).arg(common::root().join("tests/mano/make_fake_mano.py")).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let expected = serde_json::from_str(&std::fs::read_to_string(dir.join("expected.json")).unwrap()).unwrap();
    Some((dir, expected))
}

#[test]
fn forward_kinematics_match_an_independent_implementation() {
    let Some((dir, expected)) = fake_mano("forward") else { return };
    let model = mano::load_mano(&dir.join("MANO_RIGHT.pkl")).unwrap();
    let nv = expected["vertices"].as_u64().unwrap() as usize;
    assert_eq!(model.v_template.len(), nv + 1, "one vertex closes the wrist");
    for case in expected["cases"].as_array().unwrap() {
        let betas: Vec<f64> = case["betas"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let pca: Vec<f64> = case["pca"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let hand = mano::hand_model(&model, &betas, pca.len(), "fake".into());
        let v = kinematics::skin(&hand, &kinematics::frames(&hand, &pca));
        let mut worst: f64 = 0.0;
        for (k, want) in case["vertices"].as_array().unwrap().iter().enumerate() {
            let w: Vec<f64> = want.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            worst = worst.max((v[k] - Point3::new(w[0], w[1], w[2])).norm());
        }
        assert!(worst < 1e-12, "vertices differ by up to {worst}");
    }
    // The wrist is closed: no boundary, no non-manifold edge.
    let hand = mano::hand_model(&model, &[], 6, "fake".into());
    assert_eq!(edge_counts(&hand.rest), (0, 0));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn gradients_through_pca_and_blend_shapes_match_finite_differences() {
    let Some((dir, _)) = fake_mano("gradient") else { return };
    let model = mano::load_mano(&dir.join("MANO_RIGHT.pkl")).unwrap();
    for hand in [mano::hand_model(&model, &[0.5; 10], 10, "fake".into())] {
        let hand = if hand.rest.vertices.is_empty() { continue } else { hand };
        let theta: Vec<f64> = (0..10).map(|k| 0.4 * ((k as f64) * 0.9).sin()).collect();
        let c: Vec<Vector3<f64>> = (0..hand.rest.vertices.len())
            .map(|v| Vector3::new((v as f64 * 0.37).sin(), (v as f64 * 0.11).cos(), 0.3))
            .collect();
        let loss = |t: &[f64]| -> f64 {
            kinematics::skin(&hand, &kinematics::frames(&hand, t)).iter().zip(&c).map(|(p, c)| p.coords.dot(c)).sum()
        };
        let g = kinematics::articulation_gradient(&hand, &kinematics::frames(&hand, &theta), &c);
        for k in 0..theta.len() {
            let (mut up, mut down) = (theta.clone(), theta.clone());
            up[k] += 1e-6;
            down[k] -= 1e-6;
            let fd = (loss(&up) - loss(&down)) / 2e-6;
            assert!((fd - g[k]).abs() < 1e-6 * (1.0 + fd.abs()), "coefficient {k}: fd {fd} vs {}", g[k]);
        }
        // And for the mirrored (left) hand.
        let left = hand.mirrored();
        let gl = kinematics::articulation_gradient(&left, &kinematics::frames(&left, &theta), &c);
        let loss_l = |t: &[f64]| -> f64 {
            kinematics::skin(&left, &kinematics::frames(&left, t)).iter().zip(&c).map(|(p, c)| p.coords.dot(c)).sum()
        };
        let (mut up, mut down) = (theta.clone(), theta.clone());
        up[2] += 1e-6;
        down[2] -= 1e-6;
        let fd = (loss_l(&up) - loss_l(&down)) / 2e-6;
        assert!((fd - gl[2]).abs() < 1e-6 * (1.0 + fd.abs()), "mirrored: fd {fd} vs {}", gl[2]);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn files_that_are_not_mano_models_say_so() {
    let dir = std::env::temp_dir().join(format!("dina-not-mano-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let cases: [(&str, &[u8], &str); 3] = [
        ("text.pkl", b"hello", "not a Python pickle"),
        // pickle.dumps([1, 2], protocol=2)
        ("list.pkl", b"\x80\x02]q\x00(K\x01K\x02e.", "does not hold a dict"),
        // pickle.dumps({'f': 1}, protocol=2)
        ("dict.pkl", b"\x80\x02}q\x00X\x01\x00\x00\x00fq\x01K\x01s.", "no 'v_template'"),
    ];
    for (name, bytes, expected) in cases {
        let e = mano::load_mano(&write(name, bytes)).unwrap_err().to_string();
        assert!(e.contains(expected), "{name}: {e}");
    }
    assert!(mano::load_mano(Path::new("/nonexistent/MANO_RIGHT.pkl")).unwrap_err().to_string().contains("cannot read"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_mano_hand_runs_through_rina_and_dina() {
    let Some((dir, _)) = fake_mano("run") else { return };
    let demo = dir.join("demo.toml");
    std::fs::write(
        &demo,
        "[anchor]\nhand = \"MANO_RIGHT.pkl\"\npca_components = 6\nbetas = [0.5, -0.3]\n[anchor.pose]\npca_0 = 0.5\n\
         [source]\nmesh = \"builtin:ball\"\ntransform = [[0.3, 0, 0, 0.03], [0, 0.3, 0, 0], [0, 0, 0.3, 0.05], [0, 0, 0, 1]]\n\
         [interface]\nsamples = 1500\n[dina]\niterations = 30\n",
    )
    .unwrap();
    // Through the library pipeline, as `dina run` does it.
    let mut demo = dina::demo::Demo::load(&demo).unwrap();
    demo.rina.restarts = 2;
    demo.rina.iterations = 10;
    let target = dina::demo::Object {
        mesh: dina::demo::MeshSource::Builtin("ball".into()),
        transform: nalgebra::Matrix4::identity(),
    };
    let cache = dina::interface::cache::InterfaceCache::default();
    let analogy = dina::pipeline::Analogy::prepare(&demo, &target, &Default::default(), &cache).unwrap();
    let outcome = analogy.run(&dina::optimise::Silent);
    let d = outcome.dina.as_ref().expect("DINA ran");
    assert!(d.iterations >= 1);
    assert_eq!(d.pose.articulation.len(), 6);
    assert!(d.pose.articulation.iter().all(|v| v.abs() <= mano::PCA_LIMIT));
    // The report's MANO parameters put a MANO layer's hand where dina put it:
    // v = R(global_orient) (v_local - J_0) + J_0 + transl, v_local at zero global pose.
    let report = dina::pipeline::report::Report::new(&analogy, &outcome, "builtin:ball", false, 0.0);
    let json: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
    let hand = &json["dina"]["hand"];
    assert_eq!(hand["pose_space"], "mano", "{hand}");
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    let vec3 = |v: &serde_json::Value| Vector3::new(num(&v[0]), num(&v[1]), num(&v[2]));
    let model = mano::load_mano(&dir.join("MANO_RIGHT.pkl")).unwrap();
    let betas: Vec<f64> = hand["betas"].as_array().unwrap().iter().map(num).collect();
    assert_eq!(betas, vec![0.5, -0.3]);
    let pca: Vec<f64> = hand["pca"].as_array().unwrap().iter().map(num).collect();
    let local_model = mano::hand_model(&model, &betas, 6, "fake".into());
    let local = kinematics::skin(&local_model, &kinematics::frames(&local_model, &pca));
    let j0 = Vector3::from(model.joints(&model.shaped(&betas))[0]);
    let rotation = nalgebra::Rotation3::from_scaled_axis(vec3(&hand["global_orient"]));
    let transl = vec3(&hand["transl"]);
    let world = analogy.final_mesh(&outcome);
    let worst = local
        .iter()
        .zip(&world.vertices)
        .map(|(v, w)| (Point3::from(rotation * (v.coords - j0) + j0 + transl) - w).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "MANO parameters reproduce the mesh to {worst} m");
    // hand_pose is hands_mean + pca . components (45 numbers).
    let hand_pose: Vec<f64> = hand["hand_pose"].as_array().unwrap().iter().map(num).collect();
    assert_eq!(hand_pose.len(), 45);
    let expect: Vec<f64> = (0..45)
        .map(|i| model.hands_mean[i] + (0..6).map(|k| pca[k] * model.hands_components[k][i]).sum::<f64>())
        .collect();
    assert!(hand_pose.iter().zip(&expect).all(|(a, b)| (a - b).abs() < 1e-12));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn captured_mano_poses_in_every_form_give_the_numpy_hand() {
    let Some((dir, expected)) = fake_mano("capture") else { return };
    let c = &expected["capture"];
    let list = |v: &serde_json::Value| {
        v.as_array().unwrap().iter().map(|x| format!("{:.17e}", x.as_f64().unwrap())).collect::<Vec<_>>().join(", ")
    };
    let want: Vec<Point3<f64>> = c["vertices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Point3::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap(), p[2].as_f64().unwrap()))
        .collect();
    let orient_full = format!("{}, {}", list(&c["global_orient"]), list(&c["full"]));
    let head = "[anchor]\nhand = \"MANO_RIGHT.pkl\"\npca_components = 45\n";
    let tail = "[source]\nmesh = \"builtin:ball\"\n";
    let betas = format!("betas = [{}]\n", list(&c["betas"]));
    let forms: Vec<(&str, String)> = vec![
        (
            "48 axis-angle numbers, flat-hand mean",
            format!("{head}{betas}[anchor.mano]\nhand_pose = [{orient_full}]\nflat_hand_mean = true\ntransl = [{}]\n{tail}", list(&c["transl"])),
        ),
        (
            "45 numbers relative to the mean, global_orient apart",
            format!(
                "{head}{betas}[anchor.mano]\nhand_pose = [{}]\nglobal_orient = [{}]\ntransl = [{}]\n{tail}",
                list(&c["hand_pose"]),
                list(&c["global_orient"]),
                list(&c["transl"])
            ),
        ),
        (
            "PCA-coded",
            format!(
                "{head}{betas}[anchor.mano]\npca = [{}]\nglobal_orient = [{}]\ntransl = [{}]\n{tail}",
                list(&c["pca45"]),
                list(&c["global_orient"]),
                list(&c["transl"])
            ),
        ),
        (
            ".npz with named keys",
            format!("{head}[anchor.mano]\nfile = \"capture.npz\"\nhand_pose = \"hand_pose\"\nglobal_orient = \"global_orient\"\ntransl = \"transl\"\nbetas = \"betas\"\n{tail}"),
        ),
        (
            ".json with named keys",
            format!("{head}[anchor.mano]\nfile = \"capture.json\"\nhand_pose = \"hand_pose\"\nglobal_orient = \"global_orient\"\ntransl = \"transl\"\nbetas = \"betas\"\n{tail}"),
        ),
        (
            ".npz, optimised in the axis-angle space",
            format!("{head}pose_space = \"axis_angle\"\n[anchor.mano]\nfile = \"capture.npz\"\nhand_pose = \"hand_pose\"\nglobal_orient = \"global_orient\"\ntransl = \"transl\"\nbetas = \"betas\"\n{tail}"),
        ),
    ];
    for (what, text) in forms {
        let path = dir.join("capture_demo.toml");
        std::fs::write(&path, &text).unwrap();
        let demo = dina::demo::Demo::load(&path).unwrap_or_else(|e| panic!("{what}: {e}"));
        let loaded =
            demo.anchor.load(dina::mesh::load::DEFAULT_WELD_TOLERANCE).unwrap_or_else(|e| panic!("{what}: {e}"));
        let worst = want.iter().zip(&loaded.mesh.vertices).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "{what}: vertices differ from numpy by up to {worst} m");
    }
    // Bad forms say what is wrong.
    let bad = [
        ("[anchor.mano]\nhand_pose = [0.1, 0.2]\n", "hand_pose: 2 numbers"),
        (
            "[anchor.mano]\nfile = \"capture.npz\"\nhand_pose = \"poses\"\n",
            "no float array 'poses'; it has betas, global_orient, hand_pose, transl",
        ),
        ("[anchor.mano]\nhand_pose = \"hand_pose\"\n", "no anchor.mano.file"),
        ("[anchor.mano]\nfile = \"missing.npz\"\nhand_pose = \"hand_pose\"\n", "missing.npz"),
        ("[anchor.mano]\npca = [1, 2]\nhand_pose = [1, 2, 3]\n", "not both"),
    ];
    for (table, expect) in bad {
        let path = dir.join("bad_demo.toml");
        std::fs::write(&path, format!("{head}{table}{tail}")).unwrap();
        let e = dina::demo::Demo::load(&path).unwrap_err().to_string();
        assert!(e.contains(expect) && e.contains("bad_demo.toml"), "expected {expect:?} in: {e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_mano_hand_fits_its_own_keypoints() {
    let Some((dir, _)) = fake_mano("fit") else { return };
    let model = mano::load_mano(&dir.join("MANO_RIGHT.pkl")).unwrap();
    let hand = mano::hand_model(&model, &[0.3, -0.2], 10, "fake".into());
    let tips = dina::hand::keypoints::tip_vertices(&hand);
    let theta: Vec<f64> = (0..10).map(|k| 0.8 * ((k as f64) * 1.3).sin()).collect();
    let r = nalgebra::Rotation3::from_euler_angles(0.3, 1.2, -0.4).into_inner();
    let t = Vector3::new(0.1, 0.2, -0.3);
    let targets = dina::hand::keypoints::keypoints(&hand, &theta, &tips).map(|p| Point3::from(r * p.coords + t));
    let fit = dina::hand::fit::fit(&hand, &tips, &targets);
    assert!(fit.mean_error() < 1e-4, "MANO fit: mean {} m, max {} m", fit.mean_error(), fit.max_error());
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(feature = "viewer")]
#[test]
fn hot3d_mano_parameters_import_as_hot3d_places_them() {
    // `dina import hot3d --hand-model mano`: the frame's 15 PCA coefficients, betas and wrist,
    // placed as HOT3D's loader places them (smplx with the wrist's rotation as global_orient
    // and no translation, then the wrist's translation added): the shaped wrist joint J_0 lands
    // at J_0 + t, and the articulation is the frame's own PCA code.
    let Some(data) = common::shared_data() else { return };
    let Some((dir, _)) = fake_mano("hot3d") else { return };
    let hot3d = data.join("captured/hot3d");
    let seq = hot3d.join("Quest3/P0002_273c2819");
    let demo = dir.join("demo.toml");
    let out = Command::new(common::binary::bin())
        .args(["import", "hot3d"])
        .arg(&seq)
        .arg("--objects")
        .arg(hot3d.join("object_library"))
        .args(["--hand-model", "mano", "--mano-dir"])
        .arg(&dir)
        .args(["--frame", "2", "--hand", "right", "-o"])
        .arg(&demo)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let parsed = dina::demo::Demo::parse(&std::fs::read_to_string(&demo).unwrap(), &demo).unwrap();
    let dina::demo::Anchor::Hand(hand) = &parsed.anchor else { panic!("a hand demo") };
    let (model, _) = hand.model().unwrap();
    let theta = hand.articulation(&model).unwrap();
    let pose = dina::capture::hot3d::mano_pose(&seq, 43124466666666, dina::hand::Side::Right).unwrap();
    for (a, b) in theta.iter().zip(&pose.pca) {
        assert!((a - b).abs() < 1e-9, "articulation {a} vs the frame's PCA {b}");
    }
    let m = mano::load_mano(&dir.join("MANO_RIGHT.pkl")).unwrap();
    let j0 = Vector3::from(m.joints(&m.shaped(&pose.betas))[0]);
    let t = Vector3::new(pose.wrist[(0, 3)], pose.wrist[(1, 3)], pose.wrist[(2, 3)]);
    let placed = hand.placement().apply(&Point3::from(j0));
    assert!((placed.coords - (j0 + t)).norm() < 1e-9, "{placed:?} vs {:?}", j0 + t);
    // Its rotation is the wrist's.
    let r = pose.wrist.fixed_view::<3, 3>(0, 0).into_owned();
    assert!((hand.placement().rotation - r).norm() < 1e-9);
}
