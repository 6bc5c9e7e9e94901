//! The evaluation engine as a library, with no command line and no recorder: a manifest of two
//! pairs runs, its results and table are written, and a second run resumes (runs no job) and
//! writes the same table; a cancelled evaluation runs no job and says so.

mod common;

use dina::cancel::Cancel;
use dina::eval::{self, Counts, EvalError, Plan, Progress, Settings, Stage};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Counts the finished jobs and keeps what the evaluation planned.
#[derive(Default)]
struct Count {
    jobs: AtomicUsize,
    planned: Mutex<Option<Counts>>,
}

impl Progress for Count {
    fn step(&self, stage: Stage) {
        if stage == Stage::Jobs {
            self.jobs.fetch_add(1, Ordering::Relaxed);
        }
    }
    fn planned(&self, counts: &Counts) {
        *self.planned.lock().unwrap() = Some(*counts);
    }
}

/// Two pairs of the built-in rigid demo, two variants with few restarts and iterations.
fn manifest(dir: &Path) -> std::path::PathBuf {
    let demo = common::root().join("tests/demos/builtin_mug_on_rack.toml");
    let small = "rina.restarts=2,rina.iterations=10,interface.samples=1200";
    let text = format!(
        "seeds = [0]\nvariants = [\"rina@{small}\", \"only_pen@{small}\"]\n\
         [[pair]]\ndemo = \"{0}\"\ntarget = \"builtin:tall_mug\"\n\
         [[pair]]\ndemo = \"{0}\"\ntarget = \"builtin:mug\"\nscale = 0.9\n",
        demo.display()
    );
    let path = dir.join("m.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn an_evaluation_runs_through_the_library_and_resumes() {
    let dir = common::scratch("eval-library");
    let plan = Plan::load(&manifest(&dir)).unwrap();
    assert_eq!((plan.pairs.len(), plan.variants.len()), (2, 2));
    let out = dir.join("out");
    let settings = Settings { no_cache: true, ..Settings::default() };

    let first = Count::default();
    let finished = eval::run(&plan, &out, &settings, &Cancel::new(), &first).unwrap();
    assert_eq!(first.jobs.load(Ordering::Relaxed), 4);
    let planned = first.planned.lock().unwrap().unwrap();
    assert_eq!((planned.to_run, planned.done), (4, 0));
    assert_eq!(finished.counts, planned);
    assert!(!finished.interrupted && finished.failed().is_empty());
    let lines = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 4);
    let (records, bad) = eval::read_records(&out.join("results.jsonl"));
    assert!(bad.is_empty());
    assert_eq!(records.len(), 4);
    assert!(records.values().all(|r| r.scores.is_some() && r.key.len() == 64));
    // A line that is not UTF-8 is one bad line; the records around it still count.
    let mut damaged = b"\xff\xfe not text\n".to_vec();
    damaged.extend_from_slice(lines.replacen('\n', "\r\n", 1).as_bytes());
    damaged.extend_from_slice(b"{\"key\": \xc3\x28}\n");
    std::fs::write(dir.join("damaged.jsonl"), &damaged).unwrap();
    let (kept, bad) = eval::read_records(&dir.join("damaged.jsonl"));
    assert_eq!((kept.len(), bad), (4, vec![1, 6]));
    // A row per variant, in the manifest's order, each of both pairs.
    let rows = &finished.table.rows;
    assert_eq!(rows.iter().map(|r| r.variant.as_str()).collect::<Vec<_>>(), plan.variants);
    for r in rows {
        assert_eq!((r.pairs, r.seeds, r.runs, r.failed), (2, 1, 2, 0), "{r:?}");
        assert!(r.penetration_cm3.is_some() && r.ibs_difference.is_some(), "{r:?}");
    }
    let md = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert_eq!(md, finished.table.markdown);
    let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
    assert_eq!(csv, eval::table::csv(rows));
    assert_eq!(csv.lines().count(), 3);

    // The same evaluation again: every job is done, nothing runs, the same table.
    let second = Count::default();
    let again = eval::run(&plan, &out, &settings, &Cancel::new(), &second).unwrap();
    assert_eq!(second.jobs.load(Ordering::Relaxed), 0);
    assert_eq!((again.counts.to_run, again.counts.done), (0, 4));
    assert_eq!(std::fs::read_to_string(out.join("results.jsonl")).unwrap(), lines);
    assert_eq!(std::fs::read_to_string(out.join("table.md")).unwrap(), md);
    assert_eq!(std::fs::read_to_string(out.join("table.csv")).unwrap(), csv);
    assert_eq!(again.table.rows, *rows);

    // Cancelled before it starts: no job runs, the table is written, and it is an interruption.
    let cancel = Cancel::new();
    cancel.cancel();
    let fresh = dir.join("cancelled");
    match eval::run(&plan, &fresh, &settings, &cancel, &eval::Silent) {
        Err(EvalError::Interrupted { results }) => assert_eq!(results, fresh.join("results.jsonl")),
        other => panic!("expected an interruption, got {other:?}"),
    }
    assert_eq!(std::fs::read_to_string(fresh.join("results.jsonl")).unwrap(), "");
    assert!(fresh.join("table.md").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_manifest_is_an_input_error_naming_it() {
    let dir = common::scratch("eval-library-bad");
    let path = dir.join("bad.toml");
    std::fs::write(&path, "seeds = [1, 1]\n[[pair]]\ndemo = \"x.toml\"\ntarget = \"builtin:mug\"\n").unwrap();
    match Plan::load(&path) {
        Err(e @ EvalError::Input { .. }) => {
            let EvalError::Input { file, .. } = &e else { unreachable!() };
            assert_eq!(file.as_deref(), Some(path.as_path()));
            assert!(e.to_string().ends_with("bad.toml: seed 1 is listed twice; each seed runs once"), "{e}");
        }
        other => panic!("expected an input error, got {other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}
