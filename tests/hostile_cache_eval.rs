//! Hostile input around the interface cache and `dina eval` (second round), through the binary
//! as a user would meet it: damaged cache entries, resumed evaluations whose manifest or inputs
//! changed, two evaluations on one folder, bad pairs, and counts beyond any evaluation.

mod common;

use common::binary::{bin, dina, fails, text, write};
use common::scratch;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The built-in rigid demo, small (few samples, restarts and iterations), with its rack read
/// from `rack.obj` beside it (written here), so that editing that file edits the demo.
fn small_demo(dir: &Path, name: &str) -> String {
    let rack = dir.join("rack.obj");
    if !rack.exists() {
        let mesh = dina::builtin::by_name("rack").unwrap();
        dina::mesh::write::write_mesh(&rack, &mesh, "the built-in rack").unwrap();
    }
    let demo = include_str!("demos/builtin_mug_on_rack.toml").replace("\"builtin:rack\"", "\"rack.obj\"");
    write(dir, name, &format!("{demo}\n[interface]\nsamples = 1200\n[rina]\nrestarts = 2\niterations = 15\n"))
}

/// dina with some environment variables set.
fn dina_env(args: &[&str], env: &[(&str, &Path)]) -> Output {
    let mut c = Command::new(bin());
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn succeeds(out: Output, what: &str) -> String {
    let (_, err) = text(&out);
    assert!(out.status.success(), "{what}: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    err
}

/// The pose and losses of a `dina run --output` JSON (all but its timings).
fn result_of(json: &Path) -> (serde_json::Value, serde_json::Value) {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    let pick = |keys: &[&str]| {
        let picked: serde_json::Map<String, serde_json::Value> =
            keys.iter().filter_map(|k| Some((k.to_string(), v.get(*k)?.clone()))).collect();
        assert!(!picked.is_empty(), "{json:?} has none of {keys:?}: {v}");
        serde_json::Value::Object(picked)
    };
    (pick(&["anchor_transform", "rigid_transform", "itf_size", "itf_used"]), pick(&["restarts", "scores"]))
}

fn cache_files(cache: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(cache).unwrap().map(|e| e.unwrap().path()).collect()
}

/// The interface files of a cache folder (beside them: the scores' references, `.ref`).
fn interface_files(cache: &Path) -> Vec<PathBuf> {
    cache_files(cache).into_iter().filter(|p| p.extension().is_some_and(|x| x == "itf")).collect()
}

/// A cache entry with one byte flipped, cut short, from the format before the checksum, or not
/// an interface at all: each is warned about (naming the file), computed again and replaced,
/// and the result is that of a run without the cache.
#[test]
fn a_damaged_cache_entry_is_computed_again_with_a_warning() {
    let d = scratch("cache-damage");
    let cache = d.join("cache");
    let demo = small_demo(&d, "demo.toml");
    let run = |name: &str, extra: &[&str]| {
        let json = d.join(name);
        let mut args = vec!["run", &demo, "--target", "builtin:tall_mug", "--score", "fast"];
        let j = json.display().to_string();
        args.extend(["--output", &j]);
        args.extend(extra);
        let err = succeeds(dina_env(&args, &[("DINA_CACHE_DIR", &cache)]), name);
        (result_of(&json), err)
    };
    let (first, _) = run("first.json", &[]);
    let (fresh, _) = run("fresh.json", &["--no-cache"]);
    assert_eq!(first, fresh, "a first run's entry is the computed one");
    let files = interface_files(&cache);
    assert_eq!(files.len(), 1, "{files:?}");
    let entry = &files[0];
    let whole = std::fs::read(entry).unwrap();
    let (again, err) = run("again.json", &[]);
    assert!(err.contains("from the interface cache") && !err.contains("warning"), "{err}");
    assert_eq!(again, fresh);
    let mut flipped = whole.clone();
    flipped[whole.len() * 2 / 3] ^= 0x10;
    let mut old = whole[..whole.len() - 32].to_vec();
    old[..8].copy_from_slice(b"DINAITF1");
    for (damage, bytes, why) in [
        ("one byte flipped", flipped, "does not match its checksum"),
        ("cut short", whole[..whole.len() / 2].to_vec(), "does not match its checksum"),
        ("no checksum", old, "without a checksum"),
        ("not an interface", b"hello".to_vec(), "not a dina interface file"),
    ] {
        std::fs::write(entry, &bytes).unwrap();
        let (result, err) = run("damaged.json", &[]);
        assert!(
            err.contains("warning") && err.contains(&entry.display().to_string()) && err.contains(why),
            "{damage}: {err}"
        );
        assert!(err.contains("computed again") && !err.contains("from the interface cache"), "{damage}: {err}");
        assert_eq!(result, fresh, "{damage}: the same pose and losses as without the cache");
        assert_eq!(std::fs::read(entry).unwrap(), whole, "{damage}: the entry is replaced by a whole one");
        assert_eq!(interface_files(&cache), vec![entry.clone()], "{damage}");
        assert!(
            cache_files(&cache).iter().all(|f| f.extension().is_some_and(|x| x == "itf" || x == "ref")),
            "{damage}: no temporary file left"
        );
    }
}

/// An evaluation's results are kept by the jobs' content: a reordered manifest runs nothing
/// and gives the same table; a changed target, an edited mesh file of a demo and a changed
/// setting run again, and the table holds the current manifest's jobs alone.
#[test]
fn eval_resumes_by_the_jobs_content() {
    let d = scratch("eval-content");
    let demo = small_demo(&d, "demo.toml");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let pair = |target: &str| format!("[[pair]]\ndemo = \"{demo}\"\ntarget = \"{target}\"\n");
    let eval = |pairs: &[&str], what: &str| {
        let m = write(&d, "m.toml", &format!("variants = [\"rina\"]\n{}", pairs.join("")));
        let run = dina(&["eval", &m, "--out", o, "--no-cache"]);
        let (table, err) = text(&run);
        assert!(run.status.success(), "{what}: {err}");
        let row = table.lines().find(|l| l.starts_with("| rina")).unwrap_or_default().to_string();
        (row, err)
    };
    let (a, b) = (pair("builtin:tall_mug"), pair("builtin:mug"));
    let (table, err) = eval(&[&a, &b], "first");
    assert!(err.contains("2 jobs to run") && table.starts_with("| rina | 2 | 0 |"), "{err}\n{table}");
    let (reordered, err) = eval(&[&b, &a], "reordered");
    assert!(err.contains("0 jobs to run") && err.contains("2 already done"), "{err}");
    assert_eq!(reordered, table, "a reordered manifest gives the same table");
    let lines = || std::fs::read_to_string(out.join("results.jsonl")).unwrap().lines().count();
    assert_eq!(lines(), 2);
    // Another target in place of one: it runs, and the old target's record is left out.
    let (changed, err) = eval(&[&a, &pair("builtin:can")], "another target");
    assert!(err.contains("1 jobs to run") && err.contains("1 already done"), "{err}");
    assert!(
        err.contains("1 record(s) of jobs this manifest") && changed.starts_with("| rina | 2 | 0 |"),
        "{err}\n{changed}"
    );
    // The demo's mesh file edited (a comment: other bytes, the same mesh): both of its jobs again.
    let mut rack = std::fs::read_to_string(d.join("rack.obj")).unwrap();
    rack.push_str("# edited\n");
    std::fs::write(d.join("rack.obj"), rack).unwrap();
    let (_, err) = eval(&[&a, &pair("builtin:can")], "mesh edited");
    assert!(err.contains("2 jobs to run") && err.contains("0 already done"), "{err}");
    // A setting of the demo changed: again.
    let text = std::fs::read_to_string(&demo).unwrap().replace("restarts = 2", "restarts = 3");
    std::fs::write(&demo, text).unwrap();
    let (edited, err) = eval(&[&a, &pair("builtin:can")], "setting changed");
    assert!(err.contains("2 jobs to run") && edited.starts_with("| rina | 2 | 0 |"), "{err}\n{edited}");
    assert_eq!(lines(), 7, "every record is kept in the file");
}

/// Lines that are not records (NaN is not JSON; scores out of range; another program's) are
/// named and their jobs run again; records of another manifest stay out of the table.
#[test]
fn eval_ignores_foreign_and_damaged_result_lines_and_says_so() {
    let d = scratch("eval-foreign");
    let demo = small_demo(&d, "demo.toml");
    let m = write(
        &d,
        "m.toml",
        &format!("variants = [\"only_pen\"]\n[[pair]]\ndemo = \"{demo}\"\ntarget = \"builtin:mug\"\n"),
    );
    let out = d.join("out");
    let o = out.to_str().unwrap();
    succeeds(dina(&["eval", &m, "--out", o, "--no-cache"]), "first");
    let results = out.join("results.jsonl");
    let good = std::fs::read_to_string(&results).unwrap();
    let record: serde_json::Value = serde_json::from_str(good.lines().next().unwrap()).unwrap();
    let mut foreign = record.clone();
    foreign["key"] = "0|another.toml|builtin:can|1|0|only_pen".into();
    let mut out_of_range = record.clone();
    out_of_range["scores"]["f1"] = 7.0.into();
    let nan = good.lines().next().unwrap().replacen("\"penetration_cm3\":", "\"penetration_cm3\":NaN,\"x\":", 1);
    std::fs::write(&results, format!("{nan}\n{out_of_range}\n{foreign}\nnot json\n")).unwrap();
    let run = dina(&["eval", &m, "--out", o, "--no-cache"]);
    let (table, err) = text(&run);
    assert!(run.status.success(), "{err}");
    assert!(err.contains("3 line(s) are not dina eval records (line 1, 2, 4"), "{err}");
    assert!(err.contains("1 jobs to run") && err.contains("1 record(s) of jobs this manifest"), "{err}");
    assert!(table.contains("| only_pen | 1 | 0 |"), "{table}");
}

/// Holds `folder`'s eval lock, as another evaluation would, with `pid` in the file.
fn hold_lock(folder: &Path, pid: &str) -> std::fs::File {
    std::fs::create_dir_all(folder).unwrap();
    let f = std::fs::OpenOptions::new().create(true).truncate(true).write(true).open(folder.join("eval.lock")).unwrap();
    std::io::Write::write_all(&mut &f, pid.as_bytes()).unwrap();
    assert_eq!(unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) }, 0);
    f
}

/// Two evaluations on one folder: the second is refused, naming the holder; a lock file whose
/// holder has gone does not block; SLURM array tasks each lock their own shard folder.
#[test]
fn one_evaluation_at_a_time_writes_a_folder() {
    let d = scratch("eval-lock");
    let demo = small_demo(&d, "demo.toml");
    let m = write(
        &d,
        "m.toml",
        &format!("variants = [\"only_pen\", \"only_itf\"]\n[[pair]]\ndemo = \"{demo}\"\ntarget = \"builtin:mug\"\n"),
    );
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let held = hold_lock(&out, "4242");
    let err =
        fails(&["eval", &m, "--out", o, "--no-cache"], &["out", "another dina eval (process 4242)", "another --out"]);
    assert!(!out.join("results.jsonl").exists(), "nothing run: {err}");
    // A SLURM array task writes its shard's folder, whoever holds the top one.
    let env = |task: &str| {
        let mut c = Command::new(bin());
        c.args(["eval", &m, "--out", o, "--no-cache"])
            .env("SLURM_ARRAY_TASK_ID", task)
            .env("SLURM_ARRAY_TASK_COUNT", "2")
            .env("SLURM_ARRAY_TASK_MIN", "0");
        c
    };
    let shard_held = hold_lock(&out.join("shard-1-of-2"), "777");
    succeeds(env("0").output().unwrap(), "task 0 beside a held top folder and task 1's");
    assert!(out.join("shard-0-of-2/results.jsonl").exists());
    let part = out.join("shard-0-of-2/results.jsonl");
    fails(&["eval", "merge", part.to_str().unwrap(), "--out", o], &["another dina eval (process 4242)"]);
    let task1 = env("1").output().unwrap();
    assert!(!task1.status.success() && text(&task1).1.contains("process 777"), "{}", text(&task1).1);
    drop((held, shard_held));
    // Released (the holder gone, its pid left in the file): the next evaluation runs.
    assert_eq!(std::fs::read_to_string(out.join("eval.lock")).unwrap(), "4242");
    let err = succeeds(dina(&["eval", &m, "--out", o, "--no-cache"]), "after the holder");
    assert!(err.contains("2 jobs to run"), "{err}");
    let merge = dina(&["eval", "merge", out.join("results.jsonl").to_str().unwrap(), "--out", o]);
    assert!(merge.status.success(), "{}", text(&merge).1);
}

/// Every pair's demo and target are checked before any job runs, and all the bad ones listed.
#[test]
fn eval_lists_every_bad_pair_before_any_job() {
    let d = scratch("eval-bad-pairs");
    let demo = small_demo(&d, "demo.toml");
    let no_mesh = write(&d, "no_mesh.toml", &std::fs::read_to_string(&demo).unwrap().replace("rack.obj", "gone.obj"));
    let broken = write(&d, "broken.obj", "v 0 0 0\nf 1 2 3\n");
    let pairs = [
        (demo.as_str(), "builtin:mug"),
        (d.join("absent.toml").to_str().unwrap(), "builtin:mug"),
        (demo.as_str(), d.join("missing.obj").to_str().unwrap()),
        (no_mesh.as_str(), "builtin:mug"),
        (demo.as_str(), broken.as_str()),
        (demo.as_str(), "builtin:teapot"),
    ]
    .map(|(demo, target)| format!("[[pair]]\ndemo = \"{demo}\"\ntarget = \"{target}\"\n"));
    let m = write(&d, "m.toml", &format!("variants = [\"rina\"]\n{}", pairs.join("")));
    let out = d.join("out");
    let err = fails(
        &["eval", &m, "--out", out.to_str().unwrap()],
        &["m.toml", "5 of 6 entries cannot run", "no job was run", "pair 1", "absent.toml", "pair 2", "missing.obj"],
    );
    for expect in ["pair 3", "gone.obj", "pair 4", "broken.obj", "pair 5", "teapot"] {
        assert!(err.contains(expect), "{expect}: {err}");
    }
    assert!(!err.contains("pair 0 "), "{err}");
    assert!(!out.join("results.jsonl").exists(), "no job ran");
    // A library whose folder holds no demo.
    std::fs::create_dir_all(d.join("empty")).unwrap();
    let m = write(&d, "lib.toml", "[[library]]\ndemos = [\"empty\"]\ntarget = \"builtin:mug\"\n");
    fails(&["eval", &m, "--out", out.to_str().unwrap()], &["library 0", "no demo files"]);
}

/// Counts beyond any evaluation are refused at once, saying the bound; so are an --out that
/// cannot be a folder and an unusable cache folder is a warning.
#[test]
fn eval_bounds_its_counts_and_says_what_it_cannot_write() {
    let d = scratch("eval-bounds");
    let demo = small_demo(&d, "demo.toml");
    let pair = format!("[[pair]]\ndemo = \"{demo}\"\ntarget = \"builtin:mug\"\n");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let seeds: Vec<String> = (0..10_001).map(|s| s.to_string()).collect();
    let m = write(&d, "seeds.toml", &format!("seeds = [{}]\nvariants = [\"rina\"]\n{pair}", seeds.join(",")));
    fails(&["eval", &m, "--out", o], &["seeds.toml", "10001 seeds", "at most 10000"]);
    let variants: Vec<String> = (1..=257).map(|k| format!("\"dina@dina.starts={k}\"")).collect();
    let m = write(&d, "variants.toml", &format!("variants = [{}]\n{pair}", variants.join(",")));
    fails(&["eval", &m, "--out", o], &["variants.toml", "257 variants", "at most 256"]);
    let many: String = ["mug", "can", "tall_mug", "ring"]
        .iter()
        .map(|t| format!("[[pair]]\ndemo = \"{demo}\"\ntarget = \"builtin:{t}\"\n"))
        .collect();
    let m = write(
        &d,
        "jobs.toml",
        &format!("seeds = [{}]\nvariants = [{}]\n{many}", seeds[..1000].join(","), variants[..251].join(",")),
    );
    fails(&["eval", &m, "--out", o], &["jobs.toml", "1004000 jobs", "at most 1000000"]);
    fails(&["eval", &write(&d, "none.toml", "seeds = [0]\n"), "--out", o], &["none.toml", "no [[pair]]"]);
    fails(&["eval", &write(&d, "nov.toml", &format!("variants = []\n{pair}")), "--out", o], &["variants = []"]);
    assert!(!out.exists(), "nothing written for a refused manifest");
    // An --out under a file.
    let file = write(&d, "file.txt", "a file");
    let m = write(&d, "m.toml", &format!("variants = [\"only_pen\"]\n{pair}"));
    fails(&["eval", &m, "--out", &format!("{file}/out")], &["file.txt/out", "cannot create the output folder"]);
    // A cache folder that is a file: the evaluation runs, and says the cache could not be used.
    let run = dina_env(&["eval", &m, "--out", o], &[("DINA_CACHE_DIR", Path::new(&file))]);
    let err = succeeds(run, "cache folder is a file");
    assert!(err.contains("warning") && err.contains("file.txt") && err.contains("cannot keep"), "{err}");
}
