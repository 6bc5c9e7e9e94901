//! A library of demos on one target (`dina run --demos`, `dina::pipeline::library`): the
//! winner's score is the best of the ranking, a demo that fails is ranked last with its error,
//! and the result is the same on 1 and 2 threads.

mod common;

use dina::demo::{Demo, MeshSource, Object, BUILTIN_DEMO};
use dina::interface::cache::InterfaceCache;
use dina::pipeline::library::run_library;
use dina::pipeline::Options;
use std::path::Path;
use std::process::Command;

#[test]
fn the_ranking_is_by_score_and_a_failed_demo_comes_last() {
    let good = Demo::parse(BUILTIN_DEMO, Path::new("builtin:demo")).unwrap();
    let mut other = good.clone();
    other.interface.seed = 7;
    other.path = "seed7.toml".into();
    let mut broken = good.clone();
    broken.source.mesh = MeshSource::File("/nonexistent/source.obj".into());
    broken.path = "broken.toml".into();
    let target = Object { mesh: MeshSource::Builtin("slim_can".into()), transform: nalgebra::Matrix4::identity() }
        .mesh(dina::mesh::load::DEFAULT_WELD_TOLERANCE)
        .unwrap()
        .0;
    let demos = [broken, good, other];
    let library =
        run_library(&demos, &target, &Options::default(), &InterfaceCache::new(4), &dina::optimise::Silent, &|_| {});
    assert_eq!(library.ranking.len(), 3);
    assert_eq!(*library.ranking.last().unwrap(), 0, "the broken demo is last");
    let e = library.entries[0].result.as_ref().err().expect("the broken demo failed").to_string();
    assert!(e.contains("broken.toml") && e.contains("source"), "{e}");
    let scores: Vec<f64> = library.ranking[..2].iter().map(|&k| library.entries[k].score.unwrap()).collect();
    assert!(scores[0] <= scores[1], "{scores:?}");
    let winner = library.winner().unwrap();
    assert_eq!(winner.score, Some(scores[0]));
    // The score is the final objective per ITF point of L_ITF.
    let (analogy, outcome) = winner.result.as_ref().unwrap();
    let total = outcome.dina.as_ref().unwrap().terms.total;
    assert!((winner.score.unwrap() - total / analogy.setup.itf_points().0.len() as f64).abs() < 1e-15);
}

#[test]
fn a_library_of_realistic_demos_ranks_and_does_not_depend_on_threads() {
    let Some(data) = common::shared_data() else { return };
    let demos = ["builtin_pinch_banana", "cc0_tripod_gelatin_box", "builtin_wrap_soup_can", "cc0_lateral_scissors"]
        .map(|d| format!("{}/tests/demos/realistic/{d}.toml", env!("CARGO_MANIFEST_DIR")))
        .join(",");
    let target = data.join("objects/ycb/004_sugar_box.obj");
    let dir = common::scratch("library");
    let run = |threads: &str| -> serde_json::Value {
        let out = dir.join(format!("library-{threads}.json"));
        let rec = dir.join(format!("library-{threads}.rrd"));
        let status = Command::new(env!("CARGO_BIN_EXE_dina"))
            .args([
                "--threads",
                threads,
                "run",
                "--demos",
                &demos,
                "--target",
                target.to_str().unwrap(),
                "--score",
                "fast",
            ])
            .args(["--output", out.to_str().unwrap(), "--record", rec.to_str().unwrap()])
            .args(["--output-mesh", dir.join(format!("winner-{threads}.obj")).to_str().unwrap()])
            .output()
            .unwrap();
        assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
        assert!(std::fs::metadata(&rec).unwrap().len() > 10_000, "the recording holds the results");
        serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
    };
    let one = run("1");
    let ranking = one["ranking"].as_array().unwrap();
    assert_eq!(ranking.len(), 4);
    let scores: Vec<f64> = ranking.iter().map(|r| r["score_mm"].as_f64().unwrap()).collect();
    assert!(scores.windows(2).all(|w| w[0] <= w[1]), "ranked best first: {scores:?}");
    assert_eq!(one["winner"], ranking[0]["demo"], "the winner is the best of the ranking");
    assert_eq!(one["result"]["demo"], one["winner"]);
    let two = run("2");
    assert_eq!(one["ranking"], two["ranking"], "the same ranking on 1 and 2 threads");
    assert_eq!(one["result"]["anchor_transform"], two["result"]["anchor_transform"]);
    assert_eq!(one["result"]["dina"]["hand"], two["result"]["dina"]["hand"]);
    let mesh = |t: &str| std::fs::read_to_string(dir.join(format!("winner-{t}.obj"))).unwrap();
    assert_eq!(mesh("1"), mesh("2"), "the same winning mesh");
}

#[test]
fn a_library_run_checks_its_inputs_first() {
    let dir = common::scratch("library-inputs");
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_dina")).args(args).output().unwrap();
        assert!(!out.status.success(), "{args:?} should fail");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let empty = dir.to_str().unwrap();
    let e = run(&["run", "--demos", empty, "--target", "builtin:slim_can"]);
    assert!(e.contains(empty) && e.contains("holds no demo files"), "{e}");
    let demo = format!("{}/tests/demos/builtin_hand_on_can.toml", env!("CARGO_MANIFEST_DIR"));
    let e = run(&["run", "--demos", &format!("{demo},{empty}/missing.toml"), "--target", "builtin:slim_can"]);
    assert!(e.contains("missing.toml") && e.contains("no such demo file"), "{e}");
    let e = run(&["run", "--demos", &demo]);
    assert!(e.contains("--target"), "{e}");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[anchor]\nmesh = 3\n").unwrap();
    // A library of unreadable demos fails before any work (one beside readable demos is ranked
    // last: tests/hostile_inputs.rs).
    let e = run(&["run", "--demos", &bad.display().to_string(), "--target", "builtin:slim_can"]);
    assert!(e.contains("bad.toml") && e.contains("no demo file could be read"), "{e}");
    // The flags of one analogy's recorded iterations mean nothing to a library: refused, named.
    for flag in [
        &["--spawn"][..],
        &["--connect", "rerun+http://127.0.0.1:9876/proxy"],
        &["--ibs-every", "5"],
        &["--ibs-samples", "300"],
        &["--record-every", "2"],
    ] {
        let mut args = vec!["run", "--demos", &demo, "--target", "builtin:slim_can"];
        args.extend_from_slice(flag);
        let e = run(&args);
        assert!(e.contains("--demos") && e.contains(flag[0]) && e.contains("cannot be used with"), "{flag:?}: {e}");
    }
}
