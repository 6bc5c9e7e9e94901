//! Hostile input: each case through the
//! binary, as a user would meet it. `DINA_TEST_BIN` runs the cases against another `dina`
//! binary (an older build, to see which of them it gets wrong).

mod common;

use common::binary::{bin, dina, dina_within, fails, text, write};
use common::scratch;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const TETRA: &str = "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";
const RIGID_DEMO: &str = "[anchor]\nmesh = \"builtin:rack\"\n[source]\nmesh = \"builtin:mug\"\n[interface]\nsamples = 1500\n[rina]\nrestarts = 2\niterations = 20\n";

/// The built-in rigid demo file with a line changed (paths built in, so it can live anywhere).
fn rigid_demo(dir: &Path, name: &str, from: &str, to: &str) -> String {
    let demo = include_str!("demos/builtin_mug_on_rack.toml");
    assert!(demo.contains(from) || from.is_empty(), "{from}");
    write(dir, name, &demo.replacen(from, to, 1))
}

#[test]
fn polylines_are_not_faces() {
    let d = scratch("lines");
    let lines = write(&d, "lines.obj", "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nl 1 2 3 4\n");
    let good = write(&d, "good.obj", TETRA);
    fails(&["itf", "--anchor", &lines, "--source", &good], &["lines.obj", "no faces", "polyline"]);
}

#[test]
fn coordinates_beyond_floating_point_are_an_error() {
    let d = scratch("far");
    let far: String = TETRA
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(v) => {
                let c: Vec<f64> = v.split(' ').map(|x| x.parse().unwrap()).collect();
                format!("v {:e} {} {}\n", 1e30 + c[0], c[1], c[2])
            }
            None => format!("{l}\n"),
        })
        .collect();
    let far = write(&d, "far.obj", &far);
    let good = write(&d, "good.obj", TETRA);
    let err = fails(&["itf", "--anchor", &far, "--source", &good], &["far.obj", "floating point"]);
    assert!(!err.contains("millimetres"), "{err}");
    // A huge but representable mesh is told to check its units, not that it is in millimetres.
    let huge: String = TETRA.replace("0.05", "50000");
    let huge = write(&d, "huge.obj", &huge);
    let out = dina(&["itf", "--anchor", &huge, "--source", &good, "--samples", "200"]);
    let (_, err) = text(&out);
    assert!(err.contains("check the file's units") && !err.contains("millimetres"), "{err}");
}

#[test]
fn an_inside_out_target_is_flipped_and_scores_as_the_right_one() {
    let d = scratch("inside-out");
    let mug = dina::builtin::by_name("tall_mug").unwrap();
    let inverted =
        dina::mesh::Mesh::new(mug.vertices.clone(), mug.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect());
    dina::mesh::write::write_mesh(&d.join("right.obj"), &mug, "").unwrap();
    dina::mesh::write::write_mesh(&d.join("inverted.obj"), &inverted, "").unwrap();
    let demo = rigid_demo(&d, "demo.toml", "", "");
    let run = |target: &str| {
        let json = d.join(format!("{target}.json"));
        let out = dina(&[
            "run",
            &demo,
            "--target",
            d.join(format!("{target}.obj")).to_str().unwrap(),
            "--restarts",
            "2",
            "--iterations",
            "20",
            "--score",
            "fast",
            "--output",
            json.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", text(&out).1);
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
        (v, text(&out).1)
    };
    let (right, _) = run("right");
    let (inverted, err) = run("inverted");
    assert!(err.contains("inside out"), "{err}");
    assert_eq!(right["anchor_transform"], inverted["anchor_transform"]);
    assert_eq!(right["scores"], inverted["scores"]);
}

#[test]
fn too_few_samples_and_an_empty_interface_are_refused() {
    let d = scratch("samples");
    let one = write(&d, "one.toml", &RIGID_DEMO.replace("samples = 1500", "samples = 1"));
    fails(&["run", &one, "--target", "builtin:mug"], &["one.toml", "interface.samples", "at least 50"]);
    fails(&["itf", "--anchor-samples", "1", "--source-samples", "1"], &["--anchor-samples", "at least 50"]);
    // Objects a metre apart share no Voronoi face near them... but the IBS always has faces
    // between the two clouds: an empty ITF needs a source that no anchor sample faces, which
    // the minimum sample count rules out; the minimum is what stops "ITF 0 points".
    let out = dina(&["itf", "--samples", "50"]);
    assert!(out.status.success(), "{}", text(&out).1);
}

#[test]
fn a_sample_count_that_cannot_fit_is_refused_before_the_work() {
    let d = scratch("memory");
    let huge = write(&d, "huge.toml", &RIGID_DEMO.replace("samples = 1500", "samples = 1000000000"));
    let out = dina_within(&["run", &huge, "--target", "builtin:mug"], 20);
    let (_, err) = text(&out);
    assert!(!out.status.success() && err.contains("GB of memory") && err.contains("huge.toml"), "{err}");
    let out = dina_within(&["itf", "--samples", "1000000000"], 20);
    let (_, err) = text(&out);
    assert!(!out.status.success() && err.contains("GB of memory"), "{err}");
}

fn manifest(dir: &Path, body: &str) -> String {
    let demo = std::env::current_dir().unwrap().join("tests/demos/builtin_mug_on_rack.toml");
    write(dir, "m.toml", &body.replace("DEMO", &demo.display().to_string()))
}

const PAIR: &str = "[[pair]]\ndemo = \"DEMO\"\ntarget = \"builtin:tall_mug\"\n";

#[test]
fn eval_refuses_duplicates_and_bad_manifests_before_any_job() {
    let d = scratch("eval-dup");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    for (body, expect) in [
        (format!("seeds = [0, 0]\nvariants = [\"rina\"]\n{PAIR}"), "seed 0 is listed twice"),
        (format!("variants = [\"rina\", \"rina\"]\n{PAIR}"), "'rina' is listed twice"),
        (
            format!("variants = [\"rina@score.samples=100\", \"rina@score.samples=+100\"]\n{PAIR}"),
            "'rina@score.samples=100' and 'rina@score.samples=+100' are the same variant",
        ),
        (format!("variants = [\"rina\"]\n{PAIR}{PAIR}"), "pairs 0 and 1 are the same"),
        (format!("seeds = []\nvariants = [\"rina\"]\n{PAIR}"), "seeds = []"),
        (format!("variants = [\"rina\"]\n{PAIR}scale = -1\n"), "scale = -1"),
    ] {
        let m = manifest(&d, &body);
        fails(&["eval", &m, "--out", o], &["m.toml", expect]);
        assert!(
            !out.join("results.jsonl").exists()
                || std::fs::read_to_string(out.join("results.jsonl")).unwrap().is_empty(),
            "{expect}: no job ran"
        );
    }
    let m = manifest(&d, &format!("variants = [\"rina\"]\n{PAIR}"));
    fails(&["eval", &m, "--out", o, "--record-pairs", "99"], &["--record-pairs", "no pair 99"]);
    assert!(
        !out.join("results.jsonl").exists() || std::fs::read_to_string(out.join("results.jsonl")).unwrap().is_empty(),
        "refused before the work"
    );
}

#[test]
fn eval_repairs_a_torn_results_file_and_reports_failed_jobs() {
    let d = scratch("eval-torn");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let m = manifest(&d, &format!("variants = [\"rina\"]\n{PAIR}"));
    let first = dina(&["eval", &m, "--out", o]);
    assert!(first.status.success(), "{}", text(&first).1);
    let results = out.join("results.jsonl");
    // A crash while writing: half a record, no newline.
    let mut f = std::fs::OpenOptions::new().append(true).open(&results).unwrap();
    std::io::Write::write_all(&mut f, b"{\"key\":\"0|torn").unwrap();
    drop(f);
    let m = manifest(&d, &format!("variants = [\"rina\", \"only_itf\"]\n{PAIR}"));
    let second = dina(&["eval", &m, "--out", o]);
    let (_, err) = text(&second);
    assert!(second.status.success(), "{err}");
    assert!(err.contains("torn"), "{err}");
    let body = std::fs::read_to_string(&results).unwrap();
    let records: Vec<serde_json::Value> = body.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(records.iter().any(|r| r["variant"] == "only_itf"), "the next job's record is kept: {body}");
    assert!(out.join("results.jsonl.torn").exists());
    // A pair whose target is missing: refused before any job, naming the pair and the file.
    let m = manifest(&d, "variants = [\"rina\"]\n[[pair]]\ndemo = \"DEMO\"\ntarget = \"missing.obj\"\n");
    let err = fails(
        &["eval", &m, "--out", d.join("out2").to_str().unwrap()],
        &["1 of 1 entries cannot run", "pair 0", "missing.obj"],
    );
    assert!(err.contains("No such file"), "{err}");
}

#[test]
fn merge_needs_results_files() {
    let d = scratch("merge");
    let garbage = d.join("garbage.jsonl");
    std::fs::write(&garbage, (0..4000u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8).collect::<Vec<_>>())
        .unwrap();
    let o = d.join("out");
    fails(
        &["eval", "merge", garbage.to_str().unwrap(), "--out", o.to_str().unwrap()],
        &["garbage.jsonl", "no dina eval records"],
    );
    fails(&["eval", "merge", "--out", o.to_str().unwrap()], &["give the results.jsonl files"]);
    // --out names a folder: a file there is refused as `dina eval --out` refuses it.
    let g = garbage.to_str().unwrap();
    fails(&["eval", "merge", g, "--out", g], &["--out", "garbage.jsonl", "is a file, not a folder"]);
}

#[test]
fn grasp_refuses_what_it_cannot_do_well() {
    let d = scratch("grasp");
    let out = d.join("g.toml");
    let o = out.to_str().unwrap();
    let base = ["grasp", "--hand", "builtin", "--object", "builtin:can", "-o", o];
    let with = |extra: &[&str]| -> Vec<String> { base.iter().chain(extra).map(|s| s.to_string()).collect() };
    let run = |args: Vec<String>, expect: &[&str]| {
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        fails(&args, expect);
        assert!(!out.exists(), "no demo written for {args:?}");
    };
    run(with(&["--hand-transform", "2 0 0 0  0 2 0 0  0 0 2 0  0 0 0 1"]), &["--hand-transform", "rigid"]);
    run(with(&["--hand-transform", "-1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1"]), &["--hand-transform", "rigid"]);
    run(with(&["--clearance-mm", "1e9"]), &["--clearance-mm"]);
    run(with(&["--clearance-mm", "-5"]), &["--clearance-mm"]);
    // The hand placed on the can's centre: it starts inside.
    run(with(&["--hand-transform", "1 0 0 0  0 1 0 -0.05  0 0 1 0  0 0 0 1"]), &["inside the object"]);
    let tri = write(&d, "tri.obj", "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n");
    let args = ["grasp", "--hand", "builtin", "--object", &tri, "-o", o];
    fails(&args, &["tri.obj", "no volume"]);
}

#[test]
fn broken_files_are_named_for_what_is_wrong() {
    let d = scratch("files");
    let good = write(&d, "good.obj", TETRA);
    let collinear = write(&d, "line.obj", "v 0 0 0\nv 0.1 0 0\nv 0.2 0 0\nv 0.3 0 0\nf 1 2 3\nf 2 3 4\nf 1 2 4\n");
    let err = fails(&["itf", "--anchor", &collinear, "--source", &good], &["line.obj", "zero area"]);
    assert!(!err.contains("export the faces"), "{err}");
    // A binary STL that says 10 triangles and holds 2.
    let mut stl = vec![0u8; 80];
    stl.extend(10u32.to_le_bytes());
    stl.extend(vec![0u8; 100]);
    let short = d.join("short.stl");
    std::fs::write(&short, stl).unwrap();
    fails(
        &["itf", "--anchor", short.to_str().unwrap(), "--source", &good],
        &["short.stl", "10 triangles", "cut short"],
    );
    let fifo = d.join("fifo.obj");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let err =
        fails(&["itf", "--anchor", fifo.to_str().unwrap(), "--source", &good], &["fifo.obj", "not a regular file"]);
    assert!(!err.contains("directory"), "{err}");
    let err = fails(&["itf", "--anchor", "/dev/zero", "--source", &good], &["/dev/zero", "not a regular file"]);
    assert!(!err.contains("directory"), "{err}");
    let err = fails(&["itf", "--source-transform", "hello world"], &["--source-transform", "'hello'", "not a number"]);
    assert!(!err.contains("found 2"), "{err}");
    fails(&["itf", "--source-transform", "{\"a\":1}"], &["--source-transform", "JSON object"]);
}

#[test]
fn demo_settings_that_mean_nothing_are_refused() {
    let d = scratch("settings");
    let m = "builtin:mug";
    for (name, from, to, expect) in [
        ("zero.toml", "[anchor]", "[objective]\nitf = 0\npen = 0\n\n[anchor]", "both 0"),
        ("patience.toml", "[anchor]", "[rina]\npatience = 0\n\n[anchor]", "patience"),
        ("dina.toml", "[anchor]", "[dina]\niterations = 10\n\n[anchor]", "[dina]"),
    ] {
        let demo = rigid_demo(&d, name, from, to);
        fails(&["run", &demo, "--target", m], &[name, expect]);
    }
    let demo = write(&d, "ok.toml", RIGID_DEMO);
    fails(&["run", &demo, "--target", m, "--ibs-samples", "0"], &["--ibs-samples"]);
    fails(&["itf", "--weld-tolerance", "0.001"], &["--weld-tolerance", "built-in"]);
    fails(&["run", &demo, "--target", m, "--weld-tolerance", "0.001"], &["--weld-tolerance", "name none"]);
    fails(&["run", "--landscape", &demo], &["is not a number of samples", "put a demo file before --landscape"]);
    // The paper's variant sets the restarts after the flags: both given is refused.
    fails(&["run", "--variant", "paper", "--restarts", "2"], &["--restarts", "rina.restarts", "paper preset"]);
    // A transform that would place the meshes beyond floating point is refused by name.
    let far = "1 0 0 1e308  0 1 0 0  0 0 1 0  0 0 0 1";
    fails(&["run", "--target-transform", far], &["--target-transform", "entry 4", "1e308"]);
    let huge = rigid_demo(&d, "huge.toml", "-0.054", "1e300");
    fails(&["run", &huge, "--target", m], &["huge.toml", "source.transform", "entry 8", "1e300"]);
    let err = fails(&["run", &demo, "--target", m, "--seed", "-1"], &["--seed", "whole number"]);
    assert!(!err.contains("-- -1"), "{err}");
    // An output folder that does not exist is refused before the work, not after.
    let out = dina(&["run", &demo, "--target", m, "--output", "/nonexistent-dir/r.json"]);
    let (stdout, err) = text(&out);
    assert!(!out.status.success() && err.contains("/nonexistent-dir") && !stdout.contains("# dina run"), "{err}");
}

#[test]
fn more_threads_than_cores_are_warned_about() {
    let out = dina(&["--threads", "1000", "itf", "--samples", "100"]);
    let (_, err) = text(&out);
    assert!(out.status.success() && err.contains("--threads 1000") && err.contains("cores"), "{err}");
}

#[test]
fn an_interpenetrating_demo_is_warned_about_and_empty_contact_is_undefined() {
    let d = scratch("overlap");
    // The mug pushed 2 cm into the rack's post.
    let demo = include_str!("demos/builtin_mug_on_rack.toml");
    let into = demo.replacen("[source]", "[source]\n# moved into the rack", 1);
    let into = write(&d, "into.toml", &into);
    let t = std::fs::read_to_string(&into).unwrap();
    // Replace the source transform by one that puts the mug on the rack's base.
    let start = t.find("transform").unwrap();
    let end = t[start..].find("]]").map(|e| start + e + 2).unwrap_or(t.len());
    let overlapping =
        format!("{}transform = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.01], [0, 0, 0, 1]]{}", &t[..start], &t[end..]);
    let into = write(&d, "into.toml", &overlapping);
    let run = |demo: &str, name: &str| {
        let json = d.join(format!("{name}.json"));
        let args = ["run", demo, "--target", "builtin:mug", "--restarts", "2", "--iterations", "10", "--score", "fast"];
        let out = dina(&[&args[..], &["--output", json.to_str().unwrap()]].concat());
        (out, json)
    };
    let (out, _) = run(&into, "into");
    let (_, err) = text(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("interpenetrate"), "{err}");
    // Apart: the demo has no contact, so F1 is undefined, not a perfect 1.
    let apart =
        format!("{}transform = [[1, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, 1, 0.3], [0, 0, 0, 1]]{}", &t[..start], &t[end..]);
    let apart = write(&d, "apart.toml", &apart);
    let (out, json) = run(&apart, "apart");
    let (stdout, err) = text(&out);
    assert!(out.status.success(), "{err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(v["scores"]["rina"]["f1"].is_null(), "{}", v["scores"]);
    assert!(stdout.contains("contact F1 undefined"), "{stdout}");
    // dina eval counts such runs apart instead of averaging in a perfect 1.
    let m = write(
        &d,
        "m.toml",
        &format!("variants = [\"rina\"]\n[[pair]]\ndemo = \"{apart}\"\ntarget = \"builtin:mug\"\n"),
    );
    let out = dina(&["eval", &m, "--out", d.join("eval").to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out).1);
    let table = std::fs::read_to_string(d.join("eval/table.md")).unwrap();
    assert!(table.contains("F1 undefined") && table.contains("| rina | 1 | 0 | 1 | "), "{table}");
}

#[test]
fn cut_and_empty_recordings_are_told_apart_from_whole_ones() {
    let d = scratch("replay-cut");
    let rec = d.join("r.rrd");
    let demo = write(&d, "ok.toml", RIGID_DEMO);
    let out = dina(&["run", &demo, "--target", "builtin:mug", "--record", rec.to_str().unwrap(), "--ibs-every", "0"]);
    assert!(out.status.success(), "{}", text(&out).1);
    let bytes = std::fs::read(&rec).unwrap();
    let half = d.join("half.rrd");
    std::fs::write(&half, &bytes[..bytes.len() / 2]).unwrap();
    let err = fails(&["replay", half.to_str().unwrap()], &["half.rrd", "incomplete"]);
    assert!(!err.contains("identical"), "{err}");
    let empty = d.join("empty.rrd");
    std::fs::write(&empty, b"").unwrap();
    let err = fails(&["replay", empty.to_str().unwrap()], &["empty.rrd", "empty file"]);
    assert!(!err.contains("older") && !err.contains("0.1 or later"), "{err}");
}

#[test]
fn two_recordings_joined_end_to_end_are_refused_not_read_as_one() {
    let d = scratch("replay-joined");
    let demo = write(&d, "ok.toml", RIGID_DEMO);
    let record = |name: &str, seed: &str| {
        let rec = d.join(name);
        let args = ["run", &demo, "--target", "builtin:mug", "--seed", seed, "--ibs-every", "0"];
        let out = dina(&[&args[..], &["--record", rec.to_str().unwrap()]].concat());
        assert!(out.status.success(), "{}", text(&out).1);
        std::fs::read(&rec).unwrap()
    };
    let (a, b) = (record("a.rrd", "1"), record("b.rrd", "2"));
    let joined = d.join("joined.rrd");
    std::fs::write(&joined, [a, b].concat()).unwrap();
    // Read as one, the two runs' losses would interleave and the replay claim a difference.
    let err = fails(&["replay", joined.to_str().unwrap()], &["joined.rrd", "more than one recording"]);
    assert!(!err.contains("differs"), "{err}");
    let out = d.join("diff.rrd");
    let a = d.join("a.rrd");
    fails(
        &["diff", joined.to_str().unwrap(), a.to_str().unwrap(), "-o", out.to_str().unwrap()],
        &["more than one recording"],
    );
    assert!(!out.exists(), "nothing is written for a refused input");
}

#[test]
fn an_interrupted_run_says_so_in_its_output() {
    let d = scratch("interrupt");
    let json = d.join("r.json");
    let rec = d.join("r.rrd");
    let child = Command::new(bin())
        .args(["run", "--ibs-every", "1", "--record", rec.to_str().unwrap(), "--output", json.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Interrupted while the restarts run (the recording grows past its static part).
    let t0 = Instant::now();
    while std::fs::metadata(&rec).map(|m| m.len()).unwrap_or(0) < 2_000_000 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", text(&out).1);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["interrupted"], true);
    for r in v["restarts"].as_array().unwrap() {
        if r["iterations"] == 0 {
            assert!(r["terms"].is_null(), "a restart that never ran has no loss terms: {r}");
        }
    }
    // A command with no steps does not claim a step.
    let child = Command::new(bin()).args(["itf", "--samples", "150000"]).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(500));
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    let (_, err) = text(&out);
    assert!(!err.contains("at step 0"), "{err}");
}

#[test]
fn a_large_mesh_is_announced_before_its_seconds_of_reading() {
    let d = scratch("large");
    // A 17 MB OBJ: a grid of small tetrahedra.
    let mut obj = String::with_capacity(18 << 20);
    let mut k = 0usize;
    while obj.len() < 17 << 20 {
        let (x, y) = ((k % 600) as f64 * 0.001, (k / 600) as f64 * 0.001);
        for (dx, dy, dz) in [(0.0, 0.0, 0.0), (0.0005, 0.0, 0.0), (0.0, 0.0005, 0.0), (0.0, 0.0, 0.0005)] {
            obj += &format!("v {:.6} {:.6} {:.6}\n", x + dx, y + dy, dz);
        }
        let b = 4 * k + 1;
        obj += &format!(
            "f {b} {} {}\nf {b} {} {}\nf {} {} {}\nf {b} {} {}\n",
            b + 2,
            b + 1,
            b + 1,
            b + 3,
            b + 1,
            b + 2,
            b + 3,
            b + 3,
            b + 2
        );
        k += 1;
    }
    let big = write(&d, "big.obj", &obj);
    let good = write(&d, "good.obj", TETRA);
    let out = dina(&["itf", "--anchor", &big, "--source", &good, "--samples", "100"]);
    let (_, err) = text(&out);
    assert!(err.contains("reading") && err.contains("big.obj") && err.contains("MB"), "{err}");
}

/// CPU seconds (user and system, every thread) that process `pid` has used so far.
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("/proc/PID/stat");
    // Fields 14 and 15 (utime, stime), counted after the command name's closing parenthesis.
    let fields: Vec<&str> = stat[stat.rfind(')').expect("comm") + 2..].split_whitespace().collect();
    let ticks: f64 = fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap();
    ticks / unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64
}

#[test]
fn ctrl_c_stops_a_long_ibs_at_once() {
    // 6 x 10^5 samples per object: about 11 s of Delaunay on an idle machine. Ctrl-C, sent once
    // the IBS is under way, must be honoured at the next look at the stop flag, whatever phase
    // it is in. Measured in the CPU time the process uses after the Ctrl-C (all its threads,
    // from the kernel), not in wall time: a busy machine stretches wall time, not work.
    let mut child = Command::new(bin()).args(["itf", "--samples", "600000"]).stderr(Stdio::piped()).spawn().unwrap();
    let stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || std::io::read_to_string(stderr).unwrap());
    let pid = child.id();
    // Wait until it has worked 1.5 CPU seconds (it is then welding or triangulating).
    while cpu_seconds(pid) < 1.5 {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("dina itf ended ({status}) before Ctrl-C: {}", reader.join().unwrap());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let at_ctrl_c = cpu_seconds(pid);
    assert!(Command::new("kill").args(["-INT", &pid.to_string()]).status().unwrap().success());
    let (mut status, mut usage) = (0, unsafe { std::mem::zeroed::<libc::rusage>() });
    assert_eq!(unsafe { libc::wait4(pid as i32, &mut status, 0, &mut usage) }, pid as i32);
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    let after = seconds(usage.ru_utime) + seconds(usage.ru_stime) - at_ctrl_c;
    let err = reader.join().unwrap();
    assert!(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 130, "exit status {status}: {err}");
    // About 0.1 CPU second; a phase that ignored the flag would take one to ten.
    assert!(after < 1.0, "{after:.2} CPU seconds of work after Ctrl-C: {err}");
    assert!(err.contains("building the IBS of 1200000 samples") && err.contains("interrupted"), "{err}");
    drop(child);
}

#[test]
fn the_disk_check_uses_the_runs_own_size() {
    // A 64 MB disk of its own (a tmpfs; mounting needs root, as in CI).
    let dir = scratch("disk");
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64m", "tmpfs", dir.to_str().unwrap()])
        .output()
        .is_ok_and(|o| o.status.success());
    if !mounted {
        eprintln!("SKIPPED: cannot mount a small tmpfs here (needs root)");
        return;
    }
    let rec = dir.join("run.rrd");
    // The default run records about 11 MB (estimated at most 28 MB, DINA's 400 iterations all
    // recorded): it fits in 64 MB.
    let out = dina(&["run", "--record", rec.to_str().unwrap()]);
    let ok = out.status.success();
    let _ = std::fs::remove_file(&rec);
    // Every iteration's IBS is far more: refused before the work, with the estimate.
    let big = dina(&["run", "--ibs-every", "1", "--record", rec.to_str().unwrap()]);
    let _ = Command::new("umount").arg(&dir).status();
    assert!(ok, "{}", text(&out).1);
    let (_, err) = text(&big);
    assert!(!big.status.success() && err.contains("this recording takes about") && err.contains("MB free"), "{err}");
}
