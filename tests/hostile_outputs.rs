//! Hostile input, second round: outputs that are inputs or each other, outputs that cannot be
//! files, `--connect` URLs, and recordings `dina replay` cannot replay. Each case through the
//! binary, as a user would meet it; every refused case leaves its inputs as they were.

mod common;

use common::binary::{dina, dina_within, fails, text, write};
use common::scratch;
use std::path::{Path, PathBuf};

const TETRA: &str = "v 0 0 0\nv 0.05 0 0\nv 0 0 0.05\nv 0 0.05 0\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";

/// A small rigid demo on built-in meshes (a few seconds to run).
const RIGID_DEMO: &str = "[anchor]\nmesh = \"builtin:rack\"\n[source]\nmesh = \"builtin:mug\"\ntransform = [[-0.258819045103, 0.965925826289, 0.0, 0.087285570719], [0.0, 0.0, 1.0, -0.054], [0.965925826289, 0.258819045103, 0.0, -0.035318174317], [0.0, 0.0, 0.0, 1.0]]\n[interface]\nsamples = 300\n[rina]\nrestarts = 2\niterations = 10\n";

/// A built-in mesh written to a file, as a user's mesh.
fn mesh_file(dir: &Path, name: &str, builtin: &str) -> PathBuf {
    let p = dir.join(name);
    dina::mesh::write::write_mesh(&p, &dina::builtin::by_name(builtin).unwrap(), "").unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Fails with every one of `expect`, before any work (the run's first report line, printed once
/// the demo's interface is built, never appears), and leaves `kept` byte for byte as it was.
fn refused(args: &[&str], expect: &[&str], kept: &[&Path]) {
    let before: Vec<Vec<u8>> = kept.iter().map(|p| std::fs::read(p).unwrap()).collect();
    let err = fails(args, expect);
    assert!(!err.contains("RINA:") && !err.contains("IBS:"), "{args:?}: refused only after the work: {err}");
    for (p, b) in kept.iter().zip(before) {
        assert_eq!(std::fs::read(p).unwrap(), b, "{args:?}: {} was changed", p.display());
    }
}

#[test]
fn run_refuses_outputs_that_are_its_inputs_or_each_other() {
    let d = scratch("run-clash");
    std::fs::create_dir_all(d.join("sub")).unwrap();
    let rack = mesh_file(&d, "rack.obj", "rack");
    let target = mesh_file(&d, "target.obj", "tall_mug");
    let demo = write(&d, "demo.toml", &RIGID_DEMO.replace("builtin:rack", "rack.obj"));
    let demo_path = PathBuf::from(&demo);
    let keep: &[&Path] = &[&rack, &target, &demo_path];
    let out = d.join("out.json");
    let base = ["run", demo.as_str(), "--target", s(&target)];
    let with = |extra: &[&str]| -> Vec<String> { base.iter().chain(extra).map(|a| a.to_string()).collect() };
    let run = |extra: &[&str], expect: &[&str]| {
        let args = with(extra);
        refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), expect, keep);
    };
    // Two outputs, one file (not there yet): neither is written.
    run(&["--record", s(&out), "--output", s(&out)], &["--record", "--output", "out.json", "its own path"]);
    assert!(!out.exists());
    let mesh = d.join("m.obj");
    run(
        &["--output-mesh", s(&mesh), "--output-target", s(&d.join("sub/../m.obj"))],
        &["--output-mesh", "--output-target"],
    );
    // An output that is an input, however it is spelled.
    run(&["--output-target", s(&target)], &["--output-target", "--target", "target.obj", "another path"]);
    run(&["--output", &demo], &["--output", "the demo file", "demo.toml", "another path"]);
    run(&["--output-mesh", s(&d.join("sub/../rack.obj"))], &["--output-mesh", "the anchor mesh", "rack.obj"]);
    std::os::unix::fs::symlink(&target, d.join("link.rrd")).unwrap();
    run(&["--record", s(&d.join("link.rrd"))], &["--record", "--target", "link.rrd"]);
    std::fs::hard_link(&demo_path, d.join("hard.json")).unwrap();
    run(&["--output", s(&d.join("hard.json"))], &["--output", "the demo file"]);
    // The target-transform file is an input too.
    let transform = write(&d, "t.txt", "1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1");
    run(&["--target-transform", &transform, "--output", &transform], &["--output", "--target-transform", "t.txt"]);
    // A run with distinct outputs writes them all.
    let args = with(&["--output", s(&out), "--output-target", s(&mesh), "--score", "none", "--ibs-every", "0"]);
    let o = dina(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(out.is_file() && mesh.is_file());
}

#[test]
fn a_library_run_checks_every_demos_files_and_its_output_folder() {
    let d = scratch("library-clash");
    let rack = mesh_file(&d, "rack.obj", "rack");
    let a = write(&d, "a.toml", &RIGID_DEMO.replace("builtin:rack", "rack.obj"));
    let b = write(&d, "b.toml", RIGID_DEMO);
    let demos = format!("{a},{b}");
    let all = d.join("all");
    std::fs::create_dir_all(&all).unwrap();
    // A target kept where --output-all writes the second-ranked demo's mesh.
    let target = mesh_file(&all, "02_a.obj", "tall_mug");
    let keep: &[&Path] = &[&rack, &target];
    let base = ["run", "--demos", demos.as_str(), "--target", s(&target)];
    let args = |extra: &[&str]| -> Vec<String> { base.iter().chain(extra).map(|a| a.to_string()).collect() };
    let go = |extra: &[&str], expect: &[&str]| {
        let a = args(extra);
        refused(&a.iter().map(String::as_str).collect::<Vec<_>>(), expect, keep);
    };
    go(&["--output-all", s(&all)], &["--output-all", "--target", "02_a.obj"]);
    go(&["--record", s(&rack)], &["--record", "the anchor mesh", "a.toml", "rack.obj"]);
    let other = d.join("other");
    std::fs::create_dir_all(&other).unwrap();
    go(
        &["--output-all", s(&other), "--output", s(&other.join("01_b.json"))],
        &["--output-all", "--output", "01_b.json"],
    );
    go(&["--output-all", &b], &["--output-all", "b.toml", "not a folder"]);
}

#[test]
fn itf_grasp_fit_eval_and_replay_refuse_outputs_that_are_inputs() {
    let d = scratch("commands-clash");
    std::fs::create_dir_all(d.join("sub")).unwrap();
    let anchor = write(&d, "anchor.obj", TETRA);
    let source = write(&d, "source.obj", &TETRA.replace("v 0 0 0\n", "v 0.1 0.1 0.1\n"));
    let (anchor_path, source_path) = (PathBuf::from(&anchor), PathBuf::from(&source));
    let itf = ["itf", "--anchor", anchor.as_str(), "--source", source.as_str(), "--samples", "100"];
    let with =
        |base: &[&str], extra: &[&str]| -> Vec<String> { base.iter().chain(extra).map(|a| a.to_string()).collect() };
    let go = |args: Vec<String>, expect: &[&str], keep: &[&Path]| {
        refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), expect, keep)
    };
    let both: &[&Path] = &[&anchor_path, &source_path];
    go(with(&itf, &["--export", &anchor]), &["--export", "--anchor", "anchor.obj"], both);
    go(with(&itf, &["--record", s(&d.join("sub/../source.obj"))]), &["--record", "--source", "source.obj"], both);
    go(with(&itf, &["--record", s(&d.join("x")), "--export", s(&d.join("x"))]), &["--record", "--export"], both);
    std::os::unix::fs::symlink(&anchor_path, d.join("anchor-link.json")).unwrap();
    go(with(&itf, &["--export", s(&d.join("anchor-link.json"))]), &["--export", "--anchor"], both);

    let object = mesh_file(&d, "can.obj", "can");
    go(
        vec!["grasp".into(), "--object".into(), s(&object).into(), "-o".into(), s(&object).into()],
        &["--output", "--object", "can.obj", "another path"],
        &[&object],
    );

    let points: Vec<[f64; 3]> = (0..21).map(|i| [0.01 * i as f64, 0.003 * (i % 4) as f64, 0.0]).collect();
    let keypoints = write(
        &d,
        "k.json",
        &serde_json::json!({"format": "keypoints/1", "order": "mano", "units": "metres", "keypoints": points, "object": {"mesh": "can.obj"}})
            .to_string(),
    );
    let kp = PathBuf::from(&keypoints);
    go(
        vec!["fit".into(), "--keypoints".into(), keypoints.clone(), "-o".into(), s(&d.join("sub/../k.json")).into()],
        &["--output", "--keypoints", "k.json"],
        &[&kp, &object],
    );
    go(
        vec!["fit".into(), "--keypoints".into(), keypoints.clone(), "-o".into(), s(&object).into()],
        &["--output", "the object the keypoints file names", "can.obj"],
        &[&kp, &object],
    );

    // dina eval: a manifest kept where --out writes its table.
    let out = d.join("eval");
    std::fs::create_dir_all(&out).unwrap();
    let demo = write(&d, "demo.toml", RIGID_DEMO);
    let manifest = write(&out, "table.md", &format!("[[pair]]\ndemo = \"{demo}\"\ntarget = \"builtin:mug\"\n"));
    let m = PathBuf::from(&manifest);
    go(
        vec!["eval".into(), manifest.clone(), "--out".into(), s(&out).into()],
        &["--out", "the manifest", "table.md"],
        &[&m],
    );
    go(
        vec!["eval".into(), manifest.clone(), "--out".into(), demo.clone()],
        &["--out", "demo.toml", "not a folder"],
        &[&m],
    );

    // dina replay --record onto the recording it replays.
    let rec = d.join("itf.rrd");
    let o = dina(&with(&itf, &["--record", s(&rec)]).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", text(&o).1);
    std::os::unix::fs::symlink(&rec, d.join("rec-link.rrd")).unwrap();
    go(
        vec!["replay".into(), s(&rec).into(), "--record".into(), s(&d.join("rec-link.rrd")).into()],
        &["--record", "the recording", "rec-link.rrd"],
        &[&rec],
    );
}

#[test]
fn outputs_that_cannot_be_written_files_are_refused_before_the_work() {
    let d = scratch("unwritable");
    let demo = write(&d, "demo.toml", RIGID_DEMO);
    let run = ["run", demo.as_str(), "--target", "builtin:mug"];
    let go = |extra: &[&str], expect: &[&str]| {
        let args: Vec<&str> = run.iter().chain(extra).copied().collect();
        refused(&args, expect, &[]);
    };
    go(&["--output", s(&d)], &["--output", "is a folder", "file"]);
    go(&["--output", &format!("{}/", d.join("nope").display())], &["--output", "names a folder"]);
    go(&["--output-mesh", s(&d.join("missing/m.obj"))], &["--output-mesh", "does not exist", "create it first"]);
    go(&["--record", s(&d.join("demo.toml/r.rrd"))], &["--record", "is not a folder"]);
    go(&["--output", "/dev/full"], &["--output", "/dev/full", "character device", "not a regular file"]);
    // /proc takes no new files, even from root.
    go(&["--record", "/proc/dina-test.rrd"], &["--record", "/proc/dina-test.rrd", "cannot create a file"]);
    let fifo = d.join("fifo");
    let c = std::ffi::CString::new(s(&fifo)).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    // Opening a FIFO for writing would wait for a reader: refused at once instead.
    let out = dina_within(&[run.as_slice(), &["--record", s(&fifo)]].concat(), 60);
    let (_, err) = text(&out);
    assert!(!out.status.success() && err.contains("FIFO") && err.contains("--record"), "{err}");
    fails(&["itf", "--samples", "100", "--export", s(&fifo)], &["--export", "FIFO"]);
    fails(&["grasp", "-o", s(&d)], &["--output", "is a folder"]);
}

#[test]
fn connect_urls_are_checked_with_the_flags() {
    let run = ["run", "--restarts", "1", "--iterations", "5"];
    let go = |url: &str, expect: &[&str]| {
        let args: Vec<&str> = run.iter().copied().chain(["--connect", url]).collect();
        refused(&args, expect, &[]);
    };
    go("not a url", &["--connect", "rerun+http://127.0.0.1:9876/proxy"]);
    go("rerun+http://no-such-host.invalid:9876/proxy", &["--connect", "no-such-host.invalid", "cannot be resolved"]);
    // Port 1 on this machine: resolved, refused; CI greps the words.
    let err =
        fails(&[run.as_slice(), &["--connect", "rerun+http://127.0.0.1:1/proxy"]].concat(), &["nothing is listening"]);
    assert!(!err.contains("RINA:"), "{err}");
}

/// A recorded run with a file target (so the recording embeds an input file).
fn recorded_run(d: &Path) -> (PathBuf, PathBuf) {
    let target = mesh_file(d, "target.obj", "tall_mug");
    let demo = write(d, "demo.toml", RIGID_DEMO);
    let rec = d.join("run.rrd");
    let out = dina(&["run", &demo, "--target", s(&target), "--record", s(&rec), "--score", "none", "--ibs-every", "0"]);
    assert!(out.status.success(), "{}", text(&out).1);
    (rec, target)
}

#[test]
fn replay_tells_what_a_recording_is_and_checks_its_inputs() {
    let d = scratch("replay-kinds");
    let (rec, _) = recorded_run(&d);
    let bytes = std::fs::read(&rec).unwrap();
    // A whole recording replays, its embedded target matching its provenance, with a temporary
    // folder of its own that it removes; a folder named as the old one was is left alone.
    let tmp = d.join("tmp");
    std::fs::create_dir_all(tmp.join("dina-replay-1")).unwrap();
    std::fs::write(tmp.join("dina-replay-1/keep"), "mine").unwrap();
    let out = std::process::Command::new(common::binary::bin())
        .args(["replay", s(&rec)])
        .env("TMPDIR", &tmp)
        .output()
        .unwrap();
    let (stdout, stderr) = text(&out);
    assert!(out.status.success() && stdout.contains("identical"), "{stdout}{stderr}");
    let left: Vec<_> = std::fs::read_dir(&tmp).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, vec![std::ffi::OsString::from("dina-replay-1")], "replay left {left:?}");
    assert_eq!(std::fs::read_to_string(tmp.join("dina-replay-1/keep")).unwrap(), "mine");

    // Full length with its middle third changed (message headers among it, so that decoding
    // fails; bytes inside a payload could change unseen): damaged, not cut short.
    let mut damaged = bytes.clone();
    let mid = damaged.len() / 3;
    for b in &mut damaged[mid..2 * mid] {
        *b = !*b;
    }
    let path = d.join("damaged.rrd");
    std::fs::write(&path, &damaged).unwrap();
    let err = fails(&["replay", s(&path)], &["damaged.rrd", "damaged"]);
    assert!(!err.contains("cut short") && !err.contains("identical"), "{err}");
    // Cut short: said so.
    let path = d.join("cut.rrd");
    std::fs::write(&path, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let err = fails(&["replay", s(&path)], &["cut.rrd", "cut short"]);
    assert!(!err.contains("damaged"), "{err}");
    // Not a recording at all, and a zero-byte one.
    let path = write(&d, "notes.rrd", "# some notes\n");
    fails(&["replay", &path], &["notes.rrd", "not a readable Rerun recording", "dina run --record"]);
    let path = write(&d, "zero.rrd", "");
    fails(&["replay", &path], &["zero.rrd", "empty file"]);
    fails(&["replay", s(&d)], &["is a folder"]);

    // Recordings of other commands say what they are.
    let itf = d.join("itf.rrd");
    assert!(dina(&["itf", "--samples", "100", "--record", s(&itf)]).status.success());
    fails(&["replay", s(&itf)], &["itf.rrd", "recording of `dina itf`", "no replay plan"]);
    let library = d.join("library.rrd");
    let (a, b) =
        (write(&d, "a.toml", RIGID_DEMO), write(&d, "b.toml", &RIGID_DEMO.replace("restarts = 2", "restarts = 1")));
    let out = dina(&[
        "run",
        "--demos",
        &format!("{a},{b}"),
        "--target",
        "builtin:mug",
        "--score",
        "none",
        "--record",
        s(&library),
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    fails(
        &["replay", s(&library)],
        &["library.rrd", "library of demos", "dina run --demos", "replays the recording of one analogy"],
    );
}

#[test]
fn replay_refuses_an_embedded_input_that_does_not_match_its_sha256() {
    use base64::Engine as _;
    let d = scratch("replay-sha");
    let (rec, _) = recorded_run(&d);
    let contents = dina::recorder::read::read_recording(&rec).unwrap();
    let doc = |entity: &str| contents.documents[&format!("/{entity}")].clone();
    let provenance = doc(dina::recorder::paths::PROVENANCE);
    let mut plan: serde_json::Value = serde_json::from_str(&doc(dina::recorder::paths::REPLAY_PLAN)).unwrap();
    let key = "target.obj";
    let held = plan["files"][key].as_str().unwrap().to_string();
    let mut mesh = base64::engine::general_purpose::STANDARD.decode(held).unwrap();
    // One coordinate changed: a valid mesh, another run.
    let at = mesh.iter().position(|&b| b.is_ascii_digit() && b != b'9').unwrap();
    mesh[at] += 1;
    plan["files"][key] = base64::engine::general_purpose::STANDARD.encode(&mesh).into();
    let edited = d.join("edited.rrd");
    let stream = rerun::RecordingStreamBuilder::new("dina").save(&edited).unwrap();
    stream.log_static(dina::recorder::paths::PROVENANCE, &rerun::TextDocument::new(provenance)).unwrap();
    stream.log_static(dina::recorder::paths::REPLAY_PLAN, &rerun::TextDocument::new(plan.to_string())).unwrap();
    stream.flush_blocking().unwrap();
    drop(stream);
    fails(&["replay", s(&edited)], &["edited.rrd", "target", "does not match the SHA-256", "record the run again"]);
}
