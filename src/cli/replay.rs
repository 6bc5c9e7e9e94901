//! `dina replay FILE.rrd`: runs a recorded `dina run` again from what the recording holds (the
//! resolved settings and the input files themselves, in the `inputs/replay` document) and
//! compares every loss value with the recorded one, bit for bit.

use super::run::{execute, RunSettings};
use anyhow::{anyhow, bail};
use clap::Args;
use dina::demo::bundle::Bundle;
use dina::recorder::bridge::LossSample;
use dina::recorder::paths;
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

pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    if std::fs::metadata(&args.recording).is_ok_and(|m| m.is_file() && m.len() == 0) {
        bail!("{}: an empty file (0 bytes), not a recording", args.recording.display());
    }
    let contents = dina::recorder::read::read_recording(&args.recording)?;
    let text = contents.documents.get(&paths::absolute(paths::REPLAY_PLAN)).ok_or_else(|| {
        let r = args.recording.display();
        match (&contents.cut_short, contents.documents.contains_key(&paths::absolute(paths::RESULT))) {
            (Some(cut), _) => anyhow!("{r}: the recording is incomplete: it ends mid-message ({cut}) before its replay plan; it was cut short"),
            (None, false) => anyhow!(
                "{r}: holds no replay plan ({}) and no result: the recording is incomplete (cut short, or its run killed before the plan was written), or it is not a recording of `dina run`",
                paths::REPLAY_PLAN
            ),
            (None, true) => anyhow!("{r}: holds no replay plan ({}): it was not recorded by `dina run`", paths::REPLAY_PLAN),
        }
    })?;
    let plan = Bundle::from_json(text, &args.recording)?;
    if plan.git_commit != env!("DINA_GIT_COMMIT") {
        eprintln!(
            "note: recorded by dina {} (commit {}), replayed by dina {} (commit {}): results may differ",
            plan.dina_version,
            plan.git_commit,
            env!("CARGO_PKG_VERSION"),
            env!("DINA_GIT_COMMIT")
        );
    }
    let dir = std::env::temp_dir().join(format!("dina-replay-{}", std::process::id()));
    let result = plan.unpack(&dir, &args.recording).map_err(anyhow::Error::from).and_then(|(demo, target)| {
        let mut settings = RunSettings::of(demo, target, plan.target_name.clone(), args.record.clone());
        settings.options.weld_tolerance = plan.weld_tolerance;
        execute(&settings)
    });
    let _ = std::fs::remove_dir_all(&dir);
    let replayed = result?;
    let (compared, first, differing) = first_difference(&contents.scalars, &replayed);
    say!("# dina replay\n- recording: {}", args.recording.display());
    // A whole recording ends with the run's result and holds every loss value the run makes.
    let whole = contents.documents.contains_key(&paths::absolute(paths::RESULT)) && contents.cut_short.is_none();
    if !whole && first.is_none() {
        say!("- the {compared} loss values it holds are reproduced bit for bit, but the run makes {}", replayed.len());
        bail!(
            "{}: the recording is incomplete ({}): it was cut short or its run was killed; only its first {compared} of {} loss values could be compared",
            args.recording.display(),
            contents.cut_short.as_deref().map_or("it has no result document".to_string(), |e| format!("it ends mid-message: {e}")),
            replayed.len()
        );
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
