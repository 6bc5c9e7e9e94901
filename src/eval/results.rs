//! `results.jsonl`: one JSON record per finished job, appended as it finishes, in one write of
//! the whole line, so a crash leaves at most one torn line, at the end; it is repaired before
//! anything is appended. The records are read back by key (the resume), and the records of
//! several shards are joined by [`merge`].

use super::table::{write_tables, Table};
use super::{lock, EvalError, Progress};
use crate::evaluate::Scores;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// One demo's place in a library job's ranking.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct Ranked {
    pub demo: String,
    pub score_mm: Option<f64>,
    /// The L_ITF part of the score alone, mm, and the IBS difference of the result (other
    /// candidate rankings, kept to compare them).
    #[serde(default)]
    pub itf_mm: Option<f64>,
    #[serde(default)]
    pub ibs_difference: Option<f64>,
    pub f1: Option<f64>,
}

/// One job's line of `results.jsonl`.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct Record {
    /// The job's content key ([`super::content`]).
    pub key: String,
    /// The entry's place in the manifest (libraries after the pairs).
    pub pair: usize,
    pub demo: String,
    pub target: String,
    pub seed: u64,
    pub variant: String,
    /// `None` for a job that failed (then `error` says why).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub scores: Option<Scores>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub error: Option<String>,
    /// The result mesh (`keep_meshes`), relative to the output folder.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub mesh: Option<String>,
    /// The target's size over the demo's source's (each the largest distance of a vertex from
    /// its centroid, which no pose changes).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub size_ratio: Option<f64>,
    /// A library job's ranking, best first (`demo` is the winner).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub ranking: Option<Vec<Ranked>>,
    pub seconds: f64,
}

/// A results file that ends in a torn line (a crash while writing) is repaired before anything
/// is appended: the torn tail goes to `results.jsonl.torn`, and the file is cut back to its last
/// whole line. Returns what was done, for the user.
pub(super) fn repair_tail(path: &Path) -> Result<Option<String>, EvalError> {
    let Ok(bytes) = std::fs::read(path) else { return Ok(None) };
    if bytes.is_empty() || bytes.ends_with(b"\n") {
        return Ok(None);
    }
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let torn_path = path.with_extension("jsonl.torn");
    let mut torn = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&torn_path)
        .map_err(|e| EvalError::output(&torn_path, "cannot write", e))?;
    torn.write_all(&bytes[keep..])
        .and_then(|_| torn.write_all(b"\n"))
        .map_err(|e| EvalError::output(&torn_path, "cannot write", e))?;
    std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .and_then(|f| f.set_len(keep as u64))
        .map_err(|e| EvalError::output(path, "cannot cut back to its last whole line", e))?;
    Ok(Some(format!(
        "{}: its last line was torn (a crash while writing); moved it to {} ({} bytes) and kept the {} whole lines",
        path.display(),
        torn_path.display(),
        bytes.len() - keep,
        bytes[..keep].iter().filter(|&&b| b == b'\n').count()
    )))
}

/// The records of a results file by key, one per job (a job run again, as it had failed,
/// counts by its last record), and the numbers of the lines that are no record (from 1).
pub fn read_records(path: &Path) -> (BTreeMap<String, Record>, Vec<usize>) {
    // Line by line from the bytes: a line that is not UTF-8 is one bad line, not a file lost.
    let bytes = std::fs::read(path).unwrap_or_default();
    let lines = crate::text::strip_bom_bytes(&bytes).split(|&b| b == b'\n').map(std::str::from_utf8);
    let mut last: BTreeMap<String, Record> = BTreeMap::new();
    let mut bad = Vec::new();
    for (n, line) in lines.enumerate().filter(|(_, l)| !matches!(l, Ok(l) if l.trim().is_empty())) {
        let Ok(line) = line else {
            bad.push(n + 1);
            continue;
        };
        match serde_json::from_str::<Record>(line.trim_end_matches('\r')) {
            Ok(r) if r.scores.as_ref().is_none_or(plausible) => {
                last.insert(r.key.clone(), r);
            }
            _ => bad.push(n + 1),
        }
    }
    (last, bad)
}

/// Scores within their ranges (a hand-edited or foreign line may hold anything).
fn plausible(s: &Scores) -> bool {
    let unit = |x: Option<f64>| x.is_none_or(|x| (0.0..=1.0).contains(&x));
    let non_negative = |x: Option<f64>| x.is_none_or(|x| x >= 0.0 && x.is_finite());
    unit(s.precision)
        && unit(s.recall)
        && unit(s.f1)
        && non_negative(Some(s.penetration_cm3))
        && s.dv_cm3.is_finite()
        && non_negative(s.ibs_difference)
        && non_negative(s.ibs_zhao)
}

/// A note on the lines of `path` that are no record, if any.
pub(super) fn bad_lines_note(path: &Path, bad: &[usize]) -> Option<String> {
    let shown: Vec<String> = bad.iter().take(10).map(|n| n.to_string()).collect();
    (!bad.is_empty()).then(|| {
        format!(
            "{}: {} line(s) are not dina eval records (line {}{}: not JSON, another program's, or scores out of range); they are ignored and their jobs run again",
            path.display(),
            bad.len(),
            shown.join(", "),
            if bad.len() > shown.len() { ", ..." } else { "" }
        )
    })
}

/// The results file open for appending, shared by the jobs running side by side. The first
/// write that fails is kept, for the end of the run; the jobs go on.
pub(super) struct Appender {
    file: Mutex<std::fs::File>,
    error: Mutex<Option<String>>,
}

impl Appender {
    pub fn open(path: &Path) -> Result<Self, EvalError> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| EvalError::output(path, "cannot write", e))?;
        Ok(Appender { file: Mutex::new(file), error: Mutex::new(None) })
    }

    /// One write of the whole line.
    pub fn append(&self, record: &Record) {
        let line = serde_json::to_string(record).unwrap_or_default() + "\n";
        let mut f = self.file.lock().unwrap_or_else(|e| e.into_inner());
        if let Err(e) = f.write_all(line.as_bytes()).and_then(|_| f.flush()) {
            self.error.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(e.to_string());
        }
    }

    /// The first write that failed, if any.
    pub fn into_error(self) -> Option<String> {
        self.error.into_inner().unwrap_or(None)
    }
}

/// `dina eval merge`: the records of every part, a job in several keeping its last record,
/// written whole to OUT/results.jsonl (a part may be that file itself), and the table.
pub fn merge(parts: &[PathBuf], out: &Path, progress: &dyn Progress) -> Result<Table, EvalError> {
    if parts.is_empty() {
        return Err(EvalError::Input {
            file: None,
            problem: "dina eval merge: give the results.jsonl files to merge".into(),
        });
    }
    let mut all: BTreeMap<String, Record> = BTreeMap::new();
    for p in parts {
        let problem = |problem: &str| EvalError::Input { file: Some(p.clone()), problem: problem.into() };
        if !p.is_file() {
            return Err(problem("no such results file"));
        }
        let (records, bad) = read_records(p);
        if records.is_empty() {
            return Err(problem("holds no dina eval records (one JSON record per line); is it a results.jsonl?"));
        }
        if let Some(note) = bad_lines_note(p, &bad) {
            progress.warning(&note);
        }
        all.extend(records);
    }
    std::fs::create_dir_all(out).map_err(|e| EvalError::output(out, "cannot create", e))?;
    let _lock = lock::lock(out)?;
    let results = out.join("results.jsonl");
    let tmp = out.join(format!("results.jsonl.tmp{}", std::process::id()));
    let mut text = String::new();
    for r in all.values() {
        text += &(serde_json::to_string(r).unwrap_or_default() + "\n");
    }
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, &results))
        .map_err(|e| EvalError::output(&results, "cannot write", e))?;
    let records: Vec<Record> = all.into_values().collect();
    write_tables(out, &records, None, "merged")
}
