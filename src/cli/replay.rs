//! `dina replay FILE.rrd`: runs a recorded `dina run` again from what the recording holds (the
//! resolved settings and the input files themselves, in the `inputs/replay` document) and
//! compares every loss value with the recorded one, bit for bit.

use super::run::{execute, RunSettings};
use anyhow::{anyhow, bail};
use clap::Args;
use dina::demo::bundle::Bundle;
use dina::outputs::{Files, Written};
use dina::recorder::bridge::{result_report, LossSample};
use dina::recorder::paths;
use dina::recorder::read::{Damage, RecordingContents};
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// A recording made by `dina run --record`.
    recording: PathBuf,
    /// Record the replay too.
    #[arg(long)]
    record: Option<PathBuf>,
}

/// A recorded loss value the replay does not reproduce: step, entity, recorded, replayed.
type Difference = (i64, String, f64, Option<f64>);

/// Whether the recorded run was stopped before its end (its result document says so): the
/// recording then lacks the steps the replay goes on to make.
fn interrupted_run(contents: &RecordingContents) -> bool {
    let Some(json) = contents.documents.get(&paths::absolute(paths::RESULT)).and_then(|d| result_report(d)) else {
        return false;
    };
    serde_json::from_str::<serde_json::Value>(json).ok().and_then(|v| v["interrupted"].as_bool()).unwrap_or(false)
}

/// The loss series the replay makes that the recording has none of. A whole recording of a run
/// that was not interrupted holds some of every series its run makes, thinned or not (every
/// restart's and DINA's iteration 0 is recorded): such a series means the replay ran another
/// method.
fn unrecorded_series(recorded: &BTreeMap<String, Vec<(i64, f64)>>, replayed: &[LossSample]) -> Vec<String> {
    let series: std::collections::BTreeSet<&String> =
        replayed.iter().filter(|(e, _, _)| !recorded.contains_key(e)).map(|(e, _, _)| e).collect();
    series.into_iter().cloned().collect()
}

/// How many recorded loss values were compared, the first (by step) that the replay does not
/// reproduce bit for bit, and how many differ.
fn first_difference(
    recorded: &BTreeMap<String, Vec<(i64, f64)>>,
    replayed: &[LossSample],
) -> (usize, Option<Difference>, usize) {
    let now: BTreeMap<(&str, i64), f64> = replayed.iter().map(|(e, s, v)| ((e.as_str(), *s), *v)).collect();
    let (mut compared, mut differing, mut first) = (0, 0, None::<Difference>);
    for (entity, values) in recorded.iter().filter(|(e, _)| e.starts_with(&paths::absolute(paths::LOSS))) {
        for &(step, v) in values {
            compared += 1;
            let got = now.get(&(entity.as_str(), step)).copied();
            if got.map(f64::to_bits) != Some(v.to_bits()) {
                differing += 1;
                if first.as_ref().is_none_or(|f| step < f.0) {
                    first = Some((step, entity.clone(), v, got));
                }
            }
        }
    }
    (compared, first, differing)
}

/// What a recording without a replay plan is, from the documents it holds, and why it cannot
/// be replayed.
fn not_a_run(contents: &RecordingContents, r: &str) -> anyhow::Error {
    let summary = contents.documents.get(&paths::absolute(paths::SUMMARY)).map(String::as_str).unwrap_or("");
    if contents.documents.contains_key(&paths::absolute(paths::LIBRARY_RANKING)) {
        return anyhow!(
            "{r}: a recording of a library of demos (`dina run --demos`): every demo's result ranked on one target, without their optimisations; dina replay replays the recording of one analogy (`dina run --record`): record a demo of the library with `dina run DEMO --target ... --record` to replay it"
        );
    }
    for (command, what) in [("dina itf", "an interface (IBS and ITF)"), ("dina grasp", "an authored grasp")] {
        if summary.starts_with(&format!("# {command}")) {
            return anyhow!(
                "{r}: a recording of `{command}` ({what}): it holds no replay plan, as it has no optimisation to replay; dina replay replays recordings of `dina run --record`"
            );
        }
    }
    match contents.damage() {
        Some(Damage::CutShort(Some(cut))) => anyhow!(
            "{r}: the recording is incomplete: it ends mid-message ({cut}) before its replay plan; it was cut short"
        ),
        Some(Damage::CutShort(None)) => anyhow!(
            "{r}: the recording is incomplete: it ends before the recording was closed, without its replay plan; it was cut short or its run was killed"
        ),
        Some(Damage::Corrupt(e)) => anyhow!(
            "{r}: the recording is damaged: it is full length (it ends as a closed recording does) but a message in it cannot be read ({e}), before its replay plan; its bytes are not the ones dina wrote: record the run again"
        ),
        _ if contents.documents.contains_key(&paths::absolute(paths::RESULT)) => {
            anyhow!("{r}: holds no replay plan ({}): it was not recorded by `dina run`", paths::REPLAY_PLAN)
        }
        _ => anyhow!(
            "{r}: holds no replay plan ({}) and no result: the recording is incomplete (cut short, or its run killed before the plan was written), or it is not a recording of `dina run`",
            paths::REPLAY_PLAN
        ),
    }
}

/// The plan's input files against the SHA-256 the recording's provenance gives them (taken from
/// the same files when the run was recorded): a file changed since, in the recording, would
/// replay another run.
fn check_inputs(plan: &Bundle, provenance: &str, r: &str) -> anyhow::Result<()> {
    use base64::Engine as _;
    let hashes = dina::recorder::provenance::recorded_hashes(provenance);
    for (key, data) in &plan.files {
        // A .gltf's buffer files have no hash of their own (the provenance lists the .gltf);
        // the replay's bit-for-bit check still covers what they hold.
        if key.contains(dina::demo::bundle::BUFFERS) {
            continue;
        }
        // A hand's file is the anchor's input (its mesh has no hash of its own).
        let role = match key.split_once('.').map_or(key.as_str(), |(stem, _)| stem) {
            "hand" => "anchor",
            stem => stem,
        };
        let Some((_, name, recorded)) = hashes.iter().find(|(r, _, _)| r == role) else { continue };
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| anyhow!("{r}: the recording is damaged: its input file {key} cannot be decoded ({e})"))?;
        let held = dina::recorder::provenance::bytes_hash(&bytes);
        anyhow::ensure!(
            &held == recorded,
            "{r}: the recording is damaged or was edited: its {role} file ({key}, recorded from {name}) does not match the SHA-256 its provenance gives (sha256 {held}, recorded {recorded}); it would replay another run: record the run again"
        );
    }
    Ok(())
}

/// A folder of the replay's own in `$TMPDIR`: made by mkdtemp(3), with a random name no other
/// process can guess or take first (and mode 0700); removed, it alone, when dropped.
struct TempFolder(PathBuf);

impl TempFolder {
    fn new(prefix: &str) -> anyhow::Result<Self> {
        use std::os::unix::ffi::{OsStrExt, OsStringExt};
        let base = std::env::temp_dir();
        let unmade = |e: std::io::Error| {
            anyhow!(
                "cannot make a temporary folder for the recording's inputs in {} ({e}); set TMPDIR to a writable folder",
                base.display()
            )
        };
        let template = std::ffi::CString::new(base.join(format!("{prefix}XXXXXX")).as_os_str().as_bytes())
            .map_err(|e| unmade(std::io::Error::other(e)))?;
        let mut bytes = template.into_bytes_with_nul();
        // SAFETY: `bytes` is a writable, NUL-terminated template ending in XXXXXX, as mkdtemp
        // requires; it writes the name it made in place.
        if unsafe { libc::mkdtemp(bytes.as_mut_ptr().cast()) }.is_null() {
            return Err(unmade(std::io::Error::last_os_error()));
        }
        bytes.pop();
        Ok(Self(PathBuf::from(std::ffi::OsString::from_vec(bytes))))
    }
}

impl Drop for TempFolder {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    let r = args.recording.display().to_string();
    let mut files = Files::default();
    files
        .input("the recording", &args.recording)
        .output("--record", args.record.as_deref(), Written::Recording)
        .check()?;
    match std::fs::metadata(&args.recording) {
        Ok(m) if m.is_dir() => bail!("{r}: is a folder; give a recording (.rrd) made by `dina run --record`"),
        Ok(m) if !m.is_file() => bail!("{r}: not a regular file (a FIFO or a device); give a recording (.rrd) file"),
        Ok(m) if m.len() == 0 => bail!("{r}: an empty file (0 bytes), not a recording"),
        _ => {}
    }
    let contents = dina::recorder::read::read_recording(&args.recording)?;
    let text = contents.documents.get(&paths::absolute(paths::REPLAY_PLAN)).ok_or_else(|| not_a_run(&contents, &r))?;
    let plan = Bundle::from_json(text, &args.recording)?;
    match contents.documents.get(&paths::absolute(paths::PROVENANCE)) {
        Some(provenance) => check_inputs(&plan, provenance, &r)?,
        None => eprintln!(
            "warning: {r}: no provenance document, so its input files cannot be checked against their SHA-256"
        ),
    }
    if plan.git_commit != env!("DINA_GIT_COMMIT") {
        eprintln!(
            "note: recorded by dina {} (commit {}), replayed by dina {} (commit {}): results may differ",
            plan.dina_version,
            plan.git_commit,
            env!("CARGO_PKG_VERSION"),
            env!("DINA_GIT_COMMIT")
        );
    }
    let dir = TempFolder::new("dina-replay-")?;
    let result = plan.unpack(&dir.0, &args.recording).map_err(anyhow::Error::from).and_then(|(demo, target)| {
        let mut settings = RunSettings::of(demo, target, plan.target_name.clone(), args.record.clone());
        settings.options.weld_tolerance = plan.weld_tolerance;
        // The variant's settings are in the demo already; its kind (the method) is named.
        settings.options.variant = dina::pipeline::variant(&plan.variant)
            .map_err(|e| anyhow!("{r}: the replay plan's variant: {e}; it was recorded by another dina"))?;
        execute(&settings)
    });
    drop(dir);
    let replayed = result?;
    let (compared, first, differing) = first_difference(&contents.scalars, &replayed);
    say!("# dina replay\n- recording: {}", args.recording.display());
    // A whole recording ends with the run's result and holds every loss value the run makes.
    let damage = contents.damage();
    let whole = contents.documents.contains_key(&paths::absolute(paths::RESULT)) && damage.is_none();
    if !whole && first.is_none() {
        say!("- the {compared} loss values it holds are reproduced bit for bit, but the run makes {}", replayed.len());
        let (what, why) = match &damage {
            Some(Damage::Corrupt(e)) => (
                "damaged",
                format!("it is full length, but a message in it cannot be read ({e}); its bytes are not the ones dina wrote"),
            ),
            Some(Damage::CutShort(Some(e))) => ("incomplete", format!("it ends mid-message: {e}; it was cut short")),
            Some(Damage::CutShort(None)) => ("incomplete", "it ends before the recording was closed; it was cut short or its run was killed".into()),
            None => ("incomplete", "it has no result document; its run was killed before the end".into()),
        };
        bail!(
            "{r}: the recording is {what} ({why}); only its first {compared} of {} loss values could be compared",
            replayed.len()
        );
    }
    let unrecorded = unrecorded_series(&contents.scalars, &replayed);
    if let (true, false, None, Some(series)) = (whole, interrupted_run(&contents), &first, unrecorded.first()) {
        say!("- the {compared} recorded loss values are reproduced bit for bit, but the replay also makes {} series the recording has none of, first {series}", unrecorded.len());
        bail!("{r}: the replay ran another method than the recording's (their loss series differ; a recording of `dina run --variant` made before recordings named their variant replays as `dina`): record the run again with this dina");
    }
    match first {
        None if compared > 0 => {
            say!("- identical: all {compared} recorded loss values reproduced bit for bit");
            Ok(())
        }
        None => bail!("{}: holds no loss values to compare", args.recording.display()),
        Some((step, entity, was, now)) => {
            let now = now.map_or("nothing".to_string(), |v| format!("{v:e}"));
            say!("- differs: {differing} of {compared} loss values; first at step {step}, {entity}: recorded {was:e}, replayed {now}");
            bail!("the replay differs from the recording (first at step {step})")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_series_the_recording_lacks_is_named_once_and_a_thinned_one_is_not() {
        let recorded: BTreeMap<String, Vec<(i64, f64)>> =
            [("/loss/restart_0/total".to_string(), vec![(0, 1.0)])].into_iter().collect();
        let replayed: Vec<LossSample> = [
            ("/loss/restart_0/total", 0),
            ("/loss/restart_0/total", 1),
            ("/loss/dina/total", 2),
            ("/loss/dina/L_ITF", 2),
            ("/loss/dina/total", 3),
        ]
        .iter()
        .map(|&(e, s)| (e.to_string(), s, 0.5))
        .collect();
        assert_eq!(unrecorded_series(&recorded, &replayed), vec!["/loss/dina/L_ITF", "/loss/dina/total"]);
        assert!(unrecorded_series(&recorded, &replayed[..2]).is_empty());
    }
}
