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

/// A Python with numpy: the Rerun environment's (which has it), else python3.
fn python() -> Option<PathBuf> {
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
        let e = mano::load_mano(&write(name, bytes)).unwrap_err();
        assert!(e.contains(expected), "{name}: {e}");
    }
    assert!(mano::load_mano(Path::new("/nonexistent/MANO_RIGHT.pkl")).unwrap_err().contains("cannot read"));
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
    let out_json = dir.join("out.json");
    let out = Command::new(env!("CARGO_BIN_EXE_dina"))
        .args(["run", demo.to_str().unwrap(), "--target", "builtin:ball", "--restarts", "2", "--iterations", "10"])
        .args(["--output", out_json.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out_json).unwrap()).unwrap();
    let dina = &json["dina"];
    assert!(dina["iterations"].as_u64().unwrap() >= 1, "{dina}");
    let pose = dina["pose_degrees"].as_object().unwrap();
    assert_eq!(pose.len(), 6);
    assert!(pose.values().all(|v| v.as_f64().unwrap().abs() <= mano::PCA_LIMIT));
    std::fs::remove_dir_all(&dir).ok();
}
