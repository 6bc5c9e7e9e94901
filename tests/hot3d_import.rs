//! `dina import hot3d` through the binary, on HOT3D's sample in `../shared/data/captured/`: the
//! frame table, the default choice, each error, the imported hand against HOT3D's own posing,
//! and the UmeTrack hand in `dina grasp` and `dina fit`.

mod common;

use common::binary::{dina, fails, text, write};
use std::path::{Path, PathBuf};

struct Sample {
    quest: PathBuf,
    aria: PathBuf,
    objects: PathBuf,
}

fn sample() -> Option<Sample> {
    let data = common::shared_data()?;
    let hot3d = data.join("captured/hot3d");
    Some(Sample {
        quest: hot3d.join("Quest3/P0002_273c2819"),
        aria: hot3d.join("Aria/P0003_c701bd11"),
        objects: hot3d.join("object_library"),
    })
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// `dina import hot3d` of the Quest 3 sequence with the sample's object library, and `args`.
fn import(d: &Sample, args: &[&str]) -> std::process::Output {
    let (seq, objects) = (s(&d.quest), s(&d.objects));
    let mut all = vec!["import", "hot3d", seq.as_str(), "--objects", objects.as_str()];
    all.extend_from_slice(args);
    dina(&all)
}

#[test]
fn list_shows_the_mouse_grasp_in_every_frame() {
    let Some(d) = sample() else { return };
    let out = import(&d, &["--list"]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    // 15 frames, two hands each, and a header.
    let rows: Vec<&str> = stdout.lines().filter(|l| l.contains(" right ") || l.contains(" left ")).collect();
    assert_eq!(rows.len(), 30, "{stdout}");
    let right: Vec<&str> = rows.iter().copied().filter(|l| l.contains(" right ")).collect();
    assert!(right.iter().all(|l| l.contains("mouse")), "the right hand is on the mouse throughout:\n{stdout}");
    // The objects the sample has no mesh for are named.
    assert!(stdout.contains("without a mesh") && stdout.contains("coffee_pot"), "{stdout}");
}

#[test]
fn the_default_is_the_right_hand_on_the_mouse_and_the_demo_runs() {
    let Some(d) = sample() else { return };
    let dir = common::scratch("hot3d-default");
    let demo = dir.join("demo.toml");
    let out = import(&d, &["-o", &s(&demo)]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("the right hand on mouse (265826671143948)"), "{stdout}");
    let toml = std::fs::read_to_string(&demo).unwrap();
    assert!(toml.contains("umetrack_hand_user_profile.json") && toml.contains("265826671143948.glb"), "{toml}");
    // The README's run of it: on the YCB mug, recorded.
    let mug = d.objects.join("../../../objects/ycb/025_mug.obj");
    let rec = dir.join("r.rrd");
    let json = dir.join("r.json");
    let out =
        dina(&["run", &s(&demo), "--target", &s(&mug), "--record", &s(&rec), "--restarts", "3", "--output", &s(&json)]);
    let (_, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(std::fs::metadata(&rec).unwrap().len() > 10_000);
    // The keypoints are the UmeTrack hand's landmarks: the demo's wrist keypoint is the
    // captured wrist (HOT3D's frame 0, right hand: t_xyz), and DINA's result has all 21.
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let wrist: Vec<f64> = serde_json::from_value(report["keypoints"]["demo"]["mano"][0].clone()).unwrap();
    let captured = [0.18956837463378906, 0.7504779052734375, -0.17308558654785156];
    assert!(wrist.iter().zip(captured).all(|(a, b)| (a - b).abs() < 1e-6), "{wrist:?}");
    assert_eq!(report["keypoints"]["dina"]["mano"].as_array().map(Vec::len), Some(21));
}

#[test]
fn a_chosen_frame_hand_and_object() {
    let Some(d) = sample() else { return };
    let dir = common::scratch("hot3d-chosen");
    let demo = dir.join("demo.toml");
    let out = import(&d, &["--frame", "3", "--hand", "right", "--object", "mouse", "-o", &s(&demo)]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("frame 3 (43124500000000 ns)"), "{stdout}");
    // The same frame by its timestamp.
    let demo2 = dir.join("demo2.toml");
    let out = import(&d, &["--timestamp", "43124500000000", "--hand", "right", "-o", &s(&demo2)]);
    assert!(out.status.success(), "{}", text(&out).1);
    let strip = |p: &Path| -> String {
        std::fs::read_to_string(p).unwrap().lines().filter(|l| !l.starts_with('#')).collect::<Vec<_>>().join("\n")
    };
    assert_eq!(strip(&demo), strip(&demo2));
}

#[test]
fn errors_name_what_is_wrong() {
    let Some(d) = sample() else { return };
    let dir = common::scratch("hot3d-errors");
    let out = s(&dir.join("demo.toml"));
    let (seq, objects) = (s(&d.quest), s(&d.objects));
    fails(
        &["import", "hot3d", &seq, "--objects", &objects, "--timestamp", "123", "-o", &out],
        &["--timestamp 123", "nearest is frame 0"],
    );
    fails(&["import", "hot3d", &seq, "--objects", &objects, "--frame", "15", "-o", &out], &["--frame 15", "15 frames"]);
    fails(
        &["import", "hot3d", &seq, "--objects", &objects, "--object", "coffee_pot", "-o", &out],
        &["coffee_pot", "has no mesh"],
    );
    fails(
        &["import", "hot3d", &seq, "--objects", &objects, "--object", "teapot", "-o", &out],
        &["--object teapot", "mouse"],
    );
    fails(
        &["import", "hot3d", &seq, "--objects", &objects, "--hand", "middle", "-o", &out],
        &["--hand", "left or right"],
    );
    fails(&["import", "hot3d", &s(&dir), "--objects", &objects, "-o", &out], &["umetrack_hand_pose_trajectory.jsonl"]);
    fails(&["import", "hot3d", &seq, "--objects", &objects, "--hand-model", "mano", "-o", &out], &["--mano-dir"]);

    // A copy of the sequence whose masks say a frame's poses are missing.
    let copy = dir.join("seq");
    std::fs::create_dir_all(copy.join("masks")).unwrap();
    for f in [
        "umetrack_hand_pose_trajectory.jsonl",
        "dynamic_objects.csv",
        "umetrack_hand_user_profile.json",
        "mano_hand_pose_trajectory.jsonl",
    ] {
        std::fs::copy(d.quest.join(f), copy.join(f)).unwrap();
    }
    let masks = std::fs::read_to_string(d.quest.join("masks/mask_hand_pose_available.csv")).unwrap();
    let broken = masks.replacen("43124500000000,1201-1,True", "43124500000000,1201-1,False", 1);
    assert_ne!(broken, masks);
    write(&copy.join("masks"), "mask_hand_pose_available.csv", &broken);
    let objects_mask = std::fs::read_to_string(d.quest.join("masks/mask_object_pose_available.csv")).unwrap();
    write(
        &copy.join("masks"),
        "mask_object_pose_available.csv",
        &objects_mask.replacen("43124533333333,1201-2,True", "43124533333333,1201-2,False", 1),
    );
    let seq = s(&copy);
    fails(
        &["import", "hot3d", &seq, "--objects", &objects, "--frame", "3", "-o", &out],
        &["frame 3", "mask_hand_pose_available.csv", "not available"],
    );
    fails(
        &["import", "hot3d", &seq, "--objects", &objects, "--frame", "4", "-o", &out],
        &["frame 4", "mask_object_pose_available.csv"],
    );
    // An object with no pose in a frame.
    let poses = std::fs::read_to_string(d.quest.join("dynamic_objects.csv")).unwrap();
    let without: String = poses
        .lines()
        .filter(|l| !(l.starts_with("265826671143948,43124600000000")))
        .map(|l| format!("{l}\n"))
        .collect();
    write(&copy, "dynamic_objects.csv", &without);
    fails(
        &["import", "hot3d", &seq, "--objects", &objects, "--frame", "6", "--object", "mouse", "-o", &out],
        &["frame 6", "no pose"],
    );
    // The output may not be one of the inputs.
    let profile = s(&copy.join("umetrack_hand_user_profile.json"));
    fails(&["import", "hot3d", &seq, "--objects", &objects, "-o", &profile], &["--output"]);
}

#[test]
fn a_glb_target() {
    let Some(d) = sample() else { return };
    let dir = common::scratch("hot3d-glb-target");
    let out = dina(&[
        "run",
        "--target",
        &s(&d.objects.join("265826671143948.glb")),
        "--variant",
        "rina",
        "--restarts",
        "2",
        "--score",
        "none",
        "--output",
        &s(&dir.join("r.json")),
    ]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("265826671143948.glb") || stderr.contains("265826671143948.glb"), "{stdout}");
}

#[test]
fn the_umetrack_hand_in_grasp_and_fit() {
    let Some(d) = sample() else { return };
    let dir = common::scratch("hot3d-grasp-fit");
    let profile = s(&d.quest.join("umetrack_hand_user_profile.json"));
    let grasp = dir.join("grasp.toml");
    let out = dina(&["grasp", "--hand", &profile, "--object", "builtin:can", "-o", &s(&grasp)]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(std::fs::read_to_string(&grasp).unwrap().contains("index1_flex"), "{stdout}");
    // Fit: the captured frame's keypoints (its landmarks), fitted back onto the same UmeTrack
    // hand, come back within a millimetre.
    let demo = dir.join("demo.toml");
    let out = import(&d, &["-o", &s(&demo)]);
    assert!(out.status.success(), "{}", text(&out).1);
    let parsed = dina::demo::Demo::parse(&std::fs::read_to_string(&demo).unwrap(), &demo).unwrap();
    let dina::demo::Anchor::Hand(hand) = &parsed.anchor else { panic!("a hand demo") };
    let (model, _) = hand.model().unwrap();
    let theta = hand.articulation(&model).unwrap();
    use dina::hand::keypoints::{keypoints, tip_vertices};
    let placement = hand.placement();
    let k = keypoints(&model, &theta, &tip_vertices(&model)).map(|p| placement.apply(&p));
    let mut doc = dina::demo::keypoints::keypoints_json(&k, dina::hand::keypoints::KeypointOrder::Openpose, model.side);
    let dina::demo::MeshSource::File(mesh) = &parsed.source.mesh else { panic!("a mesh file") };
    let rows: Vec<Vec<f64>> = (0..4).map(|r| (0..4).map(|c| parsed.source.transform[(r, c)]).collect()).collect();
    doc["object"] = serde_json::json!({"mesh": s(mesh), "transform": rows});
    let kp = write(&dir, "k.json", &doc.to_string());
    let out = dina(&["fit", "--hand", &profile, "--keypoints", &kp, "-o", &s(&dir.join("fit.toml"))]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    let mean: f64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("fit error: mean "))
        .and_then(|l| l.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no fit error in {stdout}"));
    assert!(mean < 1.0, "the same hand fits its own keypoints: mean {mean} mm\n{stdout}");
}

#[test]
fn aria_frames_list_both_hands() {
    let Some(d) = sample() else { return };
    let out = dina(&["import", "hot3d", &s(&d.aria), "--objects", &s(&d.objects), "--list"]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(stdout.lines().filter(|l| l.contains(" right ") || l.contains(" left ")).count(), 136, "{stdout}");
}
