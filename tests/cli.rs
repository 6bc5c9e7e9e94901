//! The `dina` binary: bad input gives a clear message and a non-zero exit, never a panic; the
//! embedded default runs; the export holds what it says; results do not depend on thread count.

mod common;

use common::binary::{dina, fails as assert_fails, write};
use common::scratch;
use std::path::Path;
use std::process::Command;

fn write_bytes(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p.display().to_string()
}

/// A binary STL (80-byte header, count, then normal + 3 corners + attribute per triangle).
fn binary_stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend((triangles.len() as u32).to_le_bytes());
    for t in triangles {
        for _ in 0..3 {
            b.extend(0f32.to_le_bytes());
        }
        for v in t {
            for c in v {
                b.extend(c.to_le_bytes());
            }
        }
        b.extend([0u8, 0u8]);
    }
    b
}

const GOOD_OBJ: &str = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";

#[test]
fn bad_meshes_give_clear_errors() {
    let d = scratch("bad");
    let good = write(&d, "good.obj", GOOD_OBJ);
    let cases: Vec<(String, Vec<&str>)> = vec![
        (d.join("missing.obj").display().to_string(), vec!["missing.obj", "no such file"]),
        (write(&d, "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), vec!["points.obj", "no faces"]),
        (write(&d, "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"), vec!["nan.obj", "vertex 2", "NaN or infinite"]),
        (write(&d, "inf.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\ninf 0 0\n0 1 0\n3 0 1 2\n"), vec!["inf.ply", "PLY", "Line 11"]),
        (write_bytes(&d, "inf.stl", &binary_stl(&[[[0.0, 0.0, 0.0], [f32::INFINITY, 0.0, 0.0], [0.0, 1.0, 0.0]]])), vec!["inf.stl", "NaN or infinite"]),
        (write(&d, "range.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"), vec!["range.ply", "vertex 8", "only 3 vertices"]),
        (write(&d, "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"), vec!["range.obj"]),
        (write(&d, "garbage.stl", "this is not an stl file at all"), vec!["garbage.stl", "STL"]),
        (write(&d, "mesh.xyz", "1 2 3"), vec!["mesh.xyz", "unknown mesh format"]),
        (d.display().to_string(), vec!["directory"]),
    ];
    for (bad, expect) in &cases {
        assert_fails(&["itf", "--anchor", bad, "--source", &good], expect);
    }
    // Only one of the two meshes.
    assert_fails(&["itf", "--anchor", &good], &["both --anchor and --source"]);
    // Bad transforms and settings.
    assert_fails(&["itf", "--anchor-transform", "1 2 3"], &["--anchor-transform", "16 numbers"]);
    assert_fails(
        &["itf", "--source-transform", "1 0 0 0 0 1 0 0 0 0 1 0 0 0 2 1"],
        &["--source-transform", "last row"],
    );
    assert_fails(&["itf", "--samples", "0"], &["--samples"]);
    // An unwritable recording path is reported before any work.
    assert_fails(&["itf", "--record", "/nonexistent-dir/x.rrd"], &["/nonexistent-dir/x.rrd", "does not exist"]);
}

#[test]
fn warnings_for_open_and_millimetre_meshes() {
    let d = scratch("warn");
    let open = write(&d, "open.obj", "v 0 0 0\nv 100 0 0\nv 0 100 0\nv 0 0 100\nf 1 3 2\nf 1 2 4\nf 2 3 4\n");
    let good = write(&d, "good.obj", GOOD_OBJ);
    let out = dina(&["itf", "--anchor", &open, "--source", &good, "--samples", "300"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("open.obj") && err.contains("boundary edges"), "{err}");
    assert!(err.contains("millimetres"), "{err}");
}

#[test]
fn default_run_exports_consistent_json_on_any_thread_count() {
    let d = scratch("export");
    let run = |threads: &str, name: &str| -> serde_json::Value {
        let path = d.join(name);
        let out = dina(&[
            "--threads",
            threads,
            "itf",
            "--samples",
            "1500",
            "--seed",
            "4",
            "--export",
            path.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("ITF:") && text.contains("IBS:"), "{text}");
        serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
    };
    let one = run("1", "one.json");
    let two = run("2", "two.json");
    assert_eq!(one, two, "the same seed gives the same result on 1 and 2 threads");
    for key in ["anchor_samples", "source_samples", "shell", "itf", "itf_distance"] {
        assert!(one[key].as_array().is_some_and(|a| !a.is_empty()), "{key}");
    }
    assert_eq!(one["anchor_samples"].as_array().unwrap().len(), 1500);
    assert_eq!(one["shell"].as_array().unwrap().len(), 300);
    let ibs = &one["ibs"];
    let (tris, pairs) = (ibs["triangles"].as_array().unwrap(), ibs["pairs"].as_array().unwrap());
    assert_eq!(tris.len(), pairs.len());
    // The ITF is exactly the set of anchor samples named by the IBS pairs.
    let mut from_pairs: Vec<u64> = pairs.iter().map(|p| p[0].as_u64().unwrap()).collect();
    from_pairs.sort();
    from_pairs.dedup();
    let itf: Vec<u64> = one["itf"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert_eq!(itf, from_pairs);
    assert_eq!(one["itf_distance"].as_array().unwrap().len(), itf.len());
    let other_seed = {
        let path = d.join("seed5.json");
        assert!(dina(&["itf", "--samples", "1500", "--seed", "5", "--export", path.to_str().unwrap()])
            .status
            .success());
        serde_json::from_slice::<serde_json::Value>(&std::fs::read(path).unwrap()).unwrap()
    };
    assert_ne!(one["anchor_samples"], other_seed["anchor_samples"]);
}

#[test]
fn recording_is_written() {
    let d = scratch("rec");
    let path = d.join("itf.rrd");
    let out = dina(&["itf", "--samples", "800", "--record", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.len() > 10_000, "recording has content ({} bytes)", bytes.len());
    assert_eq!(&bytes[..4], b"RRF2", "an rrd file");
}

const DEMO_OK: &str = "[anchor]\nmesh = \"builtin:rack\"\n[source]\nmesh = \"builtin:mug\"\n[interface]\nsamples = 1500\n[rina]\nrestarts = 4\niterations = 30\n";

#[test]
fn run_rejects_bad_demo_files_and_targets() {
    let d = scratch("run-bad");
    let good_demo = write(&d, "good.toml", DEMO_OK);
    let no_faces = write(&d, "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            vec![write(&d, "unknown.toml", &DEMO_OK.replace("[rina]", "[rina]\nspeed = 3"))],
            vec!["unknown.toml", "speed"],
        ),
        (
            vec![write(
                &d,
                "shape.toml",
                &DEMO_OK.replace(
                    "mesh = \"builtin:mug\"",
                    "mesh = \"builtin:mug\"\ntransform = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
                ),
            )],
            vec!["shape.toml", "source.transform", "4 rows of 4"],
        ),
        (
            vec![write(&d, "missing.toml", &DEMO_OK.replace("builtin:rack", "nowhere.obj"))],
            vec!["missing.toml", "nowhere.obj", "no such file"],
        ),
        (
            vec![write(&d, "typo.toml", &DEMO_OK.replace("builtin:rack", "builtin:rak"))],
            vec!["typo.toml", "anchor.mesh", "builtin:rack"],
        ),
        (vec![d.join("absent.toml").display().to_string()], vec!["absent.toml", "cannot read"]),
        (vec![good_demo.clone()], vec!["--target"]),
        (vec![good_demo.clone(), "--target".into(), no_faces.clone()], vec!["points.obj", "no faces"]),
        (vec![good_demo.clone(), "--target".into(), "builtin:teapot".into()], vec!["builtin:teapot", "builtin:mug"]),
        (
            vec![good_demo.clone(), "--target".into(), "builtin:mug".into(), "--target-transform".into(), "1 2".into()],
            vec!["--target-transform", "16 numbers"],
        ),
        (
            vec![
                good_demo.clone(),
                "--target".into(),
                "builtin:mug".into(),
                "--record".into(),
                "/nonexistent-dir/r.rrd".into(),
            ],
            vec!["/nonexistent-dir/r.rrd"],
        ),
    ];
    for (args, expect) in &cases {
        let mut all = vec!["run"];
        all.extend(args.iter().map(|s| s.as_str()));
        assert_fails(&all, expect);
    }
    // --spawn with no viewer on PATH.
    let out = Command::new(env!("CARGO_BIN_EXE_dina"))
        .args(["run", &good_demo, "--target", "builtin:mug", "--spawn"])
        .env("PATH", d.display().to_string())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("--spawn") && err.contains("PATH") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn run_writes_output_and_recording_independently_of_threads() {
    let d = scratch("run-ok");
    let demo = write(&d, "demo.toml", DEMO_OK);
    let run = |threads: &str, name: &str, record: bool| -> serde_json::Value {
        let out_path = d.join(name);
        let rec = d.join(format!("{name}.rrd"));
        let mut args = vec![
            "--threads",
            threads,
            "run",
            &demo,
            "--target",
            "builtin:mug",
            "--target-transform",
            "0 -1 0 0.2  1 0 0 0  0 0 1 0.1  0 0 0 1",
            "--output",
            out_path.to_str().unwrap(),
        ];
        if record {
            args.extend(["--record", rec.to_str().unwrap()]);
        }
        let out = dina(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        if record {
            let bytes = std::fs::read(&rec).unwrap();
            assert!(bytes.len() > 100_000 && &bytes[..4] == b"RRF2", "a recording was written");
        }
        serde_json::from_slice(&std::fs::read(out_path).unwrap()).unwrap()
    };
    let one = run("1", "one.json", true);
    let two = run("2", "two.json", false);
    assert_eq!(one["restarts"], two["restarts"], "same losses on 1 and 2 threads, recording or not");
    assert_eq!(one["anchor_transform"], two["anchor_transform"]);
    assert_eq!(one["restarts"].as_array().unwrap().len(), 4);
    let m = one["anchor_transform"].as_array().unwrap();
    assert_eq!(m.len(), 4);
    assert_eq!(m[3], serde_json::json!([0.0, 0.0, 0.0, 1.0]));
    let chosen = one["chosen_restart"].as_u64().unwrap() as usize;
    let totals: Vec<f64> =
        one["restarts"].as_array().unwrap().iter().map(|r| r["terms"]["total"].as_f64().unwrap()).collect();
    assert!(totals.iter().all(|&t| t >= totals[chosen]), "the chosen restart has the lowest objective");
    assert!(one["timings_ms"]["rina"].as_f64().unwrap() > 0.0);
}

/// Ctrl-C halfway through a recorded run: the run stops, says where, exits with 130, and the
/// recording is closed properly (CI also checks it with `rerun rrd verify` and reads the event);
/// its replay reproduces what it holds, though the replay goes on to make what it does not.
#[test]
fn interrupted_run_closes_its_recording() {
    let d = scratch("sigint");
    let rec = d.join("interrupted.rrd");
    let mut child = Command::new(env!("CARGO_BIN_EXE_dina"))
        .args(["run", "--ibs-every", "1", "--record", rec.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the optimiser is well under way (the recording grows past its static part).
    let t0 = std::time::Instant::now();
    while std::fs::metadata(&rec).map(|m| m.len()).unwrap_or(0) < 3_000_000 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(child.try_wait().unwrap().is_none(), "still running when interrupted");
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted at step") && !err.contains("panicked"), "{err}");
    let bytes = std::fs::read(&rec).unwrap();
    assert_eq!(&bytes[..4], b"RRF2");
    let out = dina(&["replay", rec.to_str().unwrap()]);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && said.contains("identical"), "{said}{}", String::from_utf8_lossy(&out.stderr));
}

/// `dina replay` runs a recording again from what it holds (settings, input files) and finds the
/// same losses bit for bit, on a real-mesh hand demo (files embedded) and on the built-in one; a
/// recording that is not a `dina run` says so.
#[test]
fn replay_reproduces_a_recorded_run() {
    let d = scratch("replay");
    let rec = d.join("run.rrd");
    let data = std::path::Path::new("../shared/data");
    let mut args = vec!["run", "--restarts", "3", "--iterations", "20", "--record", rec.to_str().unwrap()];
    let target;
    if data.is_dir() {
        target = data.join("objects/ycb/010_potted_meat_can.obj").display().to_string();
        args.extend(["tests/demos/cc0_hand_on_soup_can.toml", "--target", &target]);
    }
    let out = dina(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Replayed on another thread count, from another directory: the recording alone suffices.
    let out = Command::new(env!("CARGO_BIN_EXE_dina"))
        .args(["replay", "--threads", "1", rec.to_str().unwrap()])
        .current_dir(&d)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("identical"), "{text}{}", String::from_utf8_lossy(&out.stderr));
    // A variant's recording replays as that variant (RINA alone: no DINA series to find).
    let rina = d.join("rina.rrd").display().to_string();
    let out = dina(&["run", "--variant", "rina@rina.restarts=2", "--iterations", "20", "--record", &rina]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = dina(&["replay", &rina]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("identical"), "{text}{}", String::from_utf8_lossy(&out.stderr));

    let demo_rec = d.join("demo.rrd");
    assert!(dina(&["demo", "--record", demo_rec.to_str().unwrap()]).status.success());
    assert_fails(&["replay", demo_rec.to_str().unwrap()], &["demo.rrd", "no replay plan"]);
    assert_fails(&["replay", d.join("none.rrd").to_str().unwrap()], &["none.rrd", "cannot open"]);
    let junk = write(&d, "junk.rrd", "not a recording");
    assert_fails(&["replay", &junk], &["junk.rrd", "not a readable Rerun recording"]);
}

/// `dina eval`: a manifest of pairs and variants gives a table; results are kept per job, so a
/// rerun does nothing new; shards split the jobs and `merge` joins them; bad manifests say why.
#[test]
fn eval_runs_resumes_shards_and_merges() {
    let d = scratch("eval");
    let demo = std::env::current_dir().unwrap().join("tests/demos/builtin_mug_on_rack.toml");
    let manifest = write(
        &d,
        "m.toml",
        &format!(
            "seeds = [0]\nvariants = [\"rina\", \"only_pen\"]\n[[pair]]\ndemo = \"{0}\"\ntarget = \"builtin:tall_mug\"\n[[pair]]\ndemo = \"{0}\"\ntarget = \"builtin:mug\"\nscale = 0.9\n",
            demo.display()
        ),
    );
    let out = |name: &str| d.join(name).display().to_string();
    let run = |args: &[&str]| {
        let o = dina(args);
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (table, _) = run(&["eval", &manifest, "--out", &out("all")]);
    assert!(table.contains("| rina | 2 | 0 |") && table.contains("| only_pen | 2 | 0 |"), "{table}");
    let lines = std::fs::read_to_string(d.join("all/results.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 4);
    // The plots: valid SVG, one series per variant.
    for plot in ["plot_f1.svg", "plot_penetration.svg", "plot_ibs.svg", "plot_f1_vs_size.svg"] {
        let svg = std::fs::read_to_string(d.join("all").join(plot)).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{plot}");
        assert_eq!(svg.matches("class=\"series\"").count(), 2, "{plot}");
        for v in ["rina", "only_pen"] {
            assert_eq!(svg.matches(&format!("data-name=\"{v}\"")).count(), 1, "{plot}: {v}");
        }
    }
    // A rerun finds everything done.
    let (_, err) = run(&["eval", &manifest, "--out", &out("all")]);
    assert!(err.contains("0 jobs to run"), "{err}");
    assert_eq!(std::fs::read_to_string(d.join("all/results.jsonl")).unwrap().lines().count(), 4);
    // Two shards, merged, give the same results as one run.
    run(&["eval", &manifest, "--out", &out("s0"), "--shard", "0/2"]);
    run(&["eval", &manifest, "--out", &out("s1"), "--shard", "1/2"]);
    let (merged, _) =
        run(&["eval", "merge", &out("s0/results.jsonl"), &out("s1/results.jsonl"), "--out", &out("merged")]);
    assert!(merged.contains("| rina | 2 | 0 |"), "{merged}");
    let f1 = |text: &str| text.lines().find(|l| l.starts_with("| rina")).map(|l| l.to_string());
    assert_eq!(f1(&merged), f1(&table), "same scores from shards as from one run");
    let bad = write(&d, "bad.toml", "variants = [\"nope\"]\n[[pair]]\ndemo = \"x.toml\"\ntarget = \"builtin:mug\"\n");
    assert_fails(&["eval", &bad, "--out", &out("bad")], &["bad.toml", "nope", "dina"]);
    assert_fails(&["eval", &out("absent.toml")], &["absent.toml", "cannot read"]);
}

/// `dina eval --record-pairs K --record-variant V` records the run of V's job: its recording
/// holds the scores of the job's record; a variant the manifest does not have is refused before
/// any work.
#[test]
fn eval_records_a_variant_of_a_pair_as_its_job_ran() {
    let d = scratch("eval-record-variant");
    let demo = std::env::current_dir().unwrap().join("tests/demos/builtin_mug_on_rack.toml");
    let manifest = write(
        &d,
        "m.toml",
        &format!(
            "seeds = [3]\nvariants = [\"rina\", \"rina@rina.restarts=2\"]\n[[pair]]\ndemo = \"{}\"\ntarget = \"builtin:tall_mug\"\n",
            demo.display()
        ),
    );
    let out = d.join("o");
    let o = out.display().to_string();
    assert_fails(
        &["eval", &manifest, "--out", &o, "--record-pairs", "0", "--record-variant", "dina"],
        &["--record-variant dina", "not a variant of", "rina@rina.restarts=2"],
    );
    assert!(!out.join("results.jsonl").exists(), "refused before any work");
    let run =
        dina(&["eval", &manifest, "--out", &o, "--record-pairs", "0", "--record-variant", "rina@rina.restarts=2"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let rec = out.join("pair-0-seed-3-rina_rina.restarts_2.rrd");
    assert!(!out.join("pair-0-seed-3.rrd").exists());
    let contents = dina::recorder::read::read_recording(&rec).unwrap();
    let result = &contents.documents[&dina::recorder::paths::absolute(dina::recorder::paths::RESULT)];
    let json = dina::recorder::bridge::result_report(result).unwrap();
    let report: serde_json::Value = serde_json::from_str(json).unwrap();
    let record = std::fs::read_to_string(out.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|r| r["variant"] == "rina@rina.restarts=2")
        .unwrap();
    assert_eq!(report["restarts"].as_array().map(|r| r.len()), Some(2), "{json}");
    for key in ["f1", "precision", "penetration_cm3", "ibs_difference", "ibs_zhao"] {
        assert_eq!(report["scores"]["rina"][key], record["scores"][key], "{key}: {json}\n{record}");
    }
}

/// A recording of a variant whose step after RINA is not DINA names that step where it names
/// the result: the legend's words (and the scores, by the report).
#[test]
fn a_recording_of_one_step_names_its_step_not_dina() {
    let d = scratch("record-one-step");
    let rec = d.join("r.rrd");
    let r = rec.display().to_string();
    let json = d.join("o.json").display().to_string();
    let run = dina(&[
        "run",
        "--variant",
        "one_step@0.1",
        "--restarts",
        "2",
        "--iterations",
        "20",
        "--score",
        "none",
        "--record",
        &r,
        "--output",
        &json,
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let contents = dina::recorder::read::read_recording(&rec).unwrap();
    let legend =
        &contents.documents[&dina::recorder::paths::absolute(&format!("{}/text", dina::recorder::paths::LEGEND_2D))];
    assert!(legend.contains("one step's result"), "{legend}");
    assert!(!legend.contains("DINA's result"), "{legend}");
}

/// DINA's losses and joint angles go to the recording as columns: every series holds a value at
/// each of DINA's iterations (the joints one more, at its result), all at the same steps.
#[test]
fn a_recording_holds_dinas_losses_and_joint_angles_at_every_recorded_iteration() {
    use dina::recorder::paths;
    let d = scratch("record-dina-series");
    let rec = d.join("r.rrd");
    let (r, json) = (rec.display().to_string(), d.join("o.json").display().to_string());
    let run = dina(&["run", "--score", "none", "--record", &r, "--output", &json]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let contents = dina::recorder::read::read_recording(&rec).unwrap();
    let steps = |entity: &str| -> Vec<i64> { contents.scalars[entity].iter().map(|(s, _)| *s).collect() };
    let losses = steps(&paths::absolute(&paths::dina_loss("total")));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let iterations = report["dina"]["iterations"].as_u64().unwrap() as usize;
    assert!(iterations > 20, "{iterations} DINA iterations");
    assert_eq!(losses.len(), iterations, "one value per DINA iteration (every one is recorded)");
    assert!(losses.windows(2).all(|w| w[0] < w[1]), "in step order: {losses:?}");
    for term in ["L_ITF", "L_PEN"] {
        assert_eq!(steps(&paths::absolute(&paths::dina_loss(term))), losses, "{term}");
    }
    let joints: Vec<&String> = contents
        .scalars
        .keys()
        .filter(|k| k.starts_with(&paths::absolute(paths::JOINTS)) && !k.ends_with("_limit"))
        .collect();
    assert!(joints.len() >= 15, "the built-in hand's dofs: {joints:?}");
    for joint in joints {
        let at = steps(joint);
        assert_eq!(at[..at.len() - 1], losses[..], "{joint}");
        assert!(at[at.len() - 1] > losses[losses.len() - 1], "{joint}: its result after its iterations");
    }
}

#[test]
fn run_variant_is_checked_before_any_work() {
    assert_fails(&["run", "--variant", "nope"], &["--variant", "'nope' unknown", "one_step"]);
    assert_fails(&["run", "--variant", "one_step"], &["--variant", "one_step@0.1"]);
    assert_fails(&["run", "--variant", "dina@dina.nope=1"], &["--variant", "dina.nope", "no such setting"]);
}

#[test]
fn dina_diff_finds_no_difference_in_a_recording_against_itself_and_the_first_step_two_seeds_differ_at() {
    let dir = scratch("diff");
    let rec = |name: &str, seed: &str| {
        let p = dir.join(name).display().to_string();
        let args =
            ["run", "--restarts", "2", "--iterations", "30", "--seed", seed, "--record-every", "3", "--record", &p];
        let out = dina(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        p
    };
    let (a, b) = (rec("a.rrd", "1"), rec("b.rrd", "2"));
    let both = dir.join("both.rrd").display().to_string();
    let out = dina(&["diff", &a, &a]);
    let said = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success() && said.contains("are identical bit for bit"), "{said}");
    assert!(said.contains("the same settings, inputs, commit and command line"), "{said}");
    let out = dina(&["diff", &a, &b, "-o", &both]);
    let said = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The two seeds draw different restarts, so restart 0's first recorded loss already differs.
    assert!(said.contains("the first at step 0 (/loss/restart_0/"), "{said}");
    assert!(said.contains("seed"), "the provenance names the seeds: {said}");
    let written = std::fs::metadata(&both).map(|m| m.len()).unwrap_or(0);
    assert!(written > 10_000, "the diff recording holds both runs ({written} bytes)");
    // It never writes over an input.
    assert_fails(&["diff", &a, &b, "-o", &a], &["are the same file"]);
}
