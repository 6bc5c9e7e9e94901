//! Keypoints in and out: `dina run --output` writes the 21 keypoints of the demo's hand and of
//! the results; fitted back with `dina fit` on the same hand they come back within 1 mm (checked
//! on the written demo file itself), fitted with the other hand the error is reported; bad
//! keypoint files get clear errors.

mod common;

use common::binary::dina;
use common::scratch;
use dina::demo::{Anchor, Demo};
use dina::hand::keypoints::{in_order, keypoints, tip_vertices, KeypointOrder};

fn mean_error_mm(stdout: &str) -> f64 {
    let line = stdout.lines().find(|l| l.starts_with("fit error: mean ")).expect("a fit error line");
    line["fit error: mean ".len()..].split_whitespace().next().unwrap().parse().unwrap()
}

/// The keypoints (`mano` order, world) of the hand a demo file describes.
fn demo_keypoints(path: &std::path::Path) -> Vec<[f64; 3]> {
    let demo = Demo::load(path).expect("the fitted demo loads");
    let Anchor::Hand(h) = &demo.anchor else { panic!("a hand demo") };
    let (model, _) = h.model().unwrap();
    let theta = h.articulation(&model).unwrap();
    let k = keypoints(&model, &theta, &tip_vertices(&model));
    let p = h.placement();
    in_order(&k.map(|x| p.apply(&x)), KeypointOrder::Mano).iter().map(|x| [x.x, x.y, x.z]).collect()
}

#[test]
fn run_output_keypoints_fit_back_within_a_millimetre() {
    let d = scratch("keypoints");
    let (r, t) = (d.join("r.json"), d.join("target.obj"));
    let out =
        dina(&["run", "--output", r.to_str().unwrap(), "--output-target", t.to_str().unwrap(), "--score", "none"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&r).unwrap()).unwrap();
    let dina_kp = &report["keypoints"]["dina"];
    assert_eq!(dina_kp["mano"].as_array().unwrap().len(), 21);
    // Both orders hold the same points: the OpenPose thumb tip (4) is the mano order's 16.
    assert_eq!(dina_kp["openpose"][4], dina_kp["mano"][16]);
    assert_eq!(report["keypoints"]["demo"]["mano"].as_array().unwrap().len(), 21);
    let file = d.join("k.json");
    let doc = serde_json::json!({
        "format": "keypoints/1", "order": "openpose", "units": "metres",
        "keypoints": dina_kp["openpose"], "object": {"mesh": "target.obj"}
    });
    std::fs::write(&file, doc.to_string()).unwrap();
    let demo = d.join("fit.toml");
    let out = dina(&["fit", "--hand", "builtin", "--keypoints", file.to_str().unwrap(), "-o", demo.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(mean_error_mm(&stdout) < 1.0, "{stdout}");
    assert!(stdout.contains("hand vertices within 2 mm"), "{stdout}");
    // The demo file as written puts the keypoints back within 1 mm on average.
    let got = demo_keypoints(&demo);
    let want: Vec<[f64; 3]> = serde_json::from_value(dina_kp["mano"].clone()).unwrap();
    let mean: f64 = got
        .iter()
        .zip(&want)
        .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt())
        .sum::<f64>()
        / 21.0;
    assert!(mean < 1e-3, "the written demo's keypoints are {:.3} mm off", mean * 1e3);
    // The other hand: the bones are normalised and the error reported.
    let Some(data) = common::shared_data() else { return };
    let cc0 = data.join("hands/makehuman_right_hand.json");
    let out = dina(&[
        "fit",
        "--hand",
        cc0.to_str().unwrap(),
        "--keypoints",
        file.to_str().unwrap(),
        "-o",
        demo.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("normalised") && stdout.contains("before normalisation"), "{stdout}");
    eprintln!("CC0 hand fitted to the built-in hand's keypoints: {stdout}");
}

#[test]
fn bad_keypoint_files_get_clear_errors() {
    let d = scratch("keypoints-bad");
    let points = |n: usize, scale: f64| -> Vec<[f64; 3]> {
        (0..n).map(|i| [0.01 * i as f64 * scale, 0.003 * (i % 4) as f64 * scale, 0.0]).collect()
    };
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "count.json",
            serde_json::json!({"format": "keypoints/1", "order": "mano", "units": "metres", "keypoints": points(20, 1.0)}).to_string(),
            vec!["count.json", "20 keypoints", "21"],
        ),
        (
            "order.json",
            serde_json::json!({"format": "keypoints/1", "order": "coco", "units": "metres", "keypoints": points(21, 1.0)}).to_string(),
            vec!["order 'coco'", "openpose"],
        ),
        (
            "nan.json",
            serde_json::json!({"format": "keypoints/1", "order": "mano", "units": "metres", "keypoints": points(21, 1.0)})
                .to_string()
                .replacen("0.01,", "NaN,", 1),
            vec!["nan.json", "NaN", "finite"],
        ),
    ];
    for (name, text, expect) in cases {
        let path = d.join(name);
        std::fs::write(&path, text).unwrap();
        let out = dina(&[
            "fit",
            "--keypoints",
            path.to_str().unwrap(),
            "--object",
            "builtin:can",
            "-o",
            d.join("x.toml").to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && !err.contains("panicked"), "{name}: {err}");
        for e in expect {
            assert!(err.contains(e), "{name}: stderr should mention {e:?}: {err}");
        }
    }
    // Millimetres given as metres: a warning, and the fit still runs.
    let path = d.join("mm.json");
    std::fs::write(&path, serde_json::json!({"format": "keypoints/1", "order": "mano", "units": "metres", "keypoints": points(21, 1000.0)}).to_string()).unwrap();
    let out = dina(&[
        "fit",
        "--keypoints",
        path.to_str().unwrap(),
        "--object",
        "builtin:can",
        "-o",
        d.join("x.toml").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("look like millimetres"), "{err}");
    // No object anywhere.
    let path = d.join("noobj.json");
    std::fs::write(
        &path,
        serde_json::json!({"format": "keypoints/1", "order": "mano", "units": "metres", "keypoints": points(21, 1.0)})
            .to_string(),
    )
    .unwrap();
    let out = dina(&["fit", "--keypoints", path.to_str().unwrap(), "-o", d.join("x.toml").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("no object"));
}
