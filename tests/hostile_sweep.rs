//! Hostile input, third round: captured inputs and flags a user can get wrong, each case through
//! the binary, as a user would meet it (`DINA_TEST_BIN` runs them against another `dina` binary).

mod common;

use common::binary::fails;

#[test]
fn an_object_library_without_the_sequences_meshes_is_blamed_on_objects() {
    let Some(data) = common::shared_data() else { return };
    let quest = data.join("captured/hot3d/Quest3/P0002_273c2819");
    // A folder that holds none of the sequence's UID.glb meshes: the sequence folder itself.
    let (seq, out) = (quest.display().to_string(), common::scratch("sweep-library").join("demo.toml"));
    let err = fails(
        &["import", "hot3d", &seq, "--objects", &seq, "-o", &out.display().to_string()],
        &["--objects", "holds the mesh of none of the objects", "265826671143948.glb", "object library"],
    );
    assert!(!err.contains("choose with --frame"), "{err}");
    assert!(!out.exists());
}

#[test]
fn pca_components_for_a_hand_that_has_none_is_refused() {
    let Some(data) = common::shared_data() else { return };
    let hot3d = data.join("captured/hot3d");
    let dir = common::scratch("sweep-pca");
    let (demo, keypoints) = (dir.join("demo.toml"), dir.join("kp.json"));
    let s = |p: &std::path::Path| p.display().to_string();
    let seq = s(&hot3d.join("Quest3/P0002_273c2819"));
    let objects = s(&hot3d.join("object_library"));
    let out = common::binary::dina(&[
        "import",
        "hot3d",
        &seq,
        "--objects",
        &objects,
        "-o",
        &s(&demo),
        "--keypoints",
        &s(&keypoints),
    ]);
    assert!(out.status.success(), "{}", common::binary::text(&out).1);
    let fitted = dir.join("fit.toml");
    for hand in ["builtin", &s(&data.join("captured/umetrack/generic_hand_model.json"))] {
        fails(
            &["fit", "--keypoints", &s(&keypoints), "--hand", hand, "--pca-components", "5", "-o", &s(&fitted)],
            &["--pca-components 5", "only for a MANO"],
        );
        assert!(!fitted.exists());
    }
}

#[test]
fn a_manifest_scale_beyond_a_transforms_is_refused_before_any_job() {
    let dir = common::scratch("sweep-scale");
    let demo = std::env::current_dir().unwrap().join("tests/demos/builtin_mug_on_rack.toml");
    let out = dir.join("out");
    for (entry, scale, expect) in [
        ("pair", "1e300", "pair 0: scale = 1e300"),
        ("pair", "1e-300", "pair 0: scale = 1e-300"),
        ("library", "1e7", "library 0: scale = 1e7"),
    ] {
        let body = match entry {
            "pair" => format!(
                "variants = [\"rina\"]\n[[pair]]\ndemo = \"{}\"\ntarget = \"builtin:tall_mug\"\nscale = {scale}\n",
                demo.display()
            ),
            _ => format!(
                "[[library]]\ndemos = [\"{}\"]\ntarget = \"builtin:tall_mug\"\nscale = {scale}\n",
                demo.display()
            ),
        };
        let m = common::binary::write(&dir, "m.toml", &body);
        fails(&["eval", &m, "--out", &out.display().to_string()], &["m.toml", expect, "1e-4 to 1e6"]);
        let results = out.join("results.jsonl");
        assert!(!results.exists() || std::fs::read_to_string(&results).unwrap().is_empty(), "{scale}: no job ran");
    }
}

#[test]
fn an_output_named_as_another_kind_of_file_leaves_that_file_as_it_is() {
    let dir = common::scratch("sweep-names");
    let s = |p: &std::path::Path| p.display().to_string();
    let recording = dir.join("earlier.rrd");
    std::fs::write(&recording, b"an earlier run's recording").unwrap();
    fails(&["run", "--score", "none", "--output", &s(&recording)], &["earlier.rrd", "writes JSON", "ending in .json"]);
    let demo = dir.join("demo.toml");
    std::fs::write(&demo, "# a demo\n").unwrap();
    fails(&["run", "--score", "none", "--record", &s(&demo)], &["demo.toml", "a Rerun recording", "ending in .rrd"]);
    assert_eq!(std::fs::read(&recording).unwrap(), b"an earlier run's recording");
    assert_eq!(std::fs::read_to_string(&demo).unwrap(), "# a demo\n");
}
