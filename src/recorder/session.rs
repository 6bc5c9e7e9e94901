//! One analogy run into its recording, written once for `dina run`, `dina replay`, `dina eval
//! --record-pairs` and the Python package: the recording opened before the work (sized by an
//! estimate), the timeless scene, the provenance and the replay plan, the optimisers followed
//! step by step, the results, the report document, and the recording closed. With no sinks it
//! is the same run without a recording, so the results never depend on whether one is made.

use super::bridge::{document, view_of, LossSample, RecordOptions, RunRecording};
use super::{paths, Layout, Level, Recorder, Sink};
use crate::cancel::Cancel;
use crate::demo::bundle::Bundle;
use crate::demo::Object;
use crate::geometry::transform::rows;
use crate::pipeline::report::Report;
use crate::pipeline::{Analogy, Outcome};
use std::time::Instant;

/// Where a run goes and what its recording shows.
pub struct Session<'a> {
    /// The target as given (for the replay plan and the provenance).
    pub target: &'a Object,
    /// How the target is named in the report and the recording.
    pub target_name: &'a str,
    pub sinks: &'a [Sink],
    pub record: RecordOptions,
    /// The thread pool the optimisers run on (`None`: rayon's global pool). The caller must not
    /// be one of its threads: it follows the optimisers while they run.
    pub pool: Option<&'a rayon::ThreadPool>,
}

/// A finished (or interrupted) run.
pub struct Finished {
    pub outcome: Outcome,
    /// The report, as the JSON of `dina run --output` and the recording's `result` document.
    pub report_json: String,
    pub report: Report,
    /// Every loss value with the entity path and step the recording uses.
    pub losses: Vec<LossSample>,
    /// `Some(step)` when `stop` was set: the results are the best reached until that step.
    pub interrupted_at: Option<i64>,
}

/// Why a run made no result: the recording could not be opened or written, the inputs could not
/// be stored in it, or the optimiser failed (what the recording holds up to there is kept).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SessionError(pub String);

/// Runs `analogy` (prepared from `session.target`) and records it to `session.sinks`; stops at
/// the next step once `stop` is set. `started` is when the caller began (the report's total).
pub fn run(analogy: &Analogy, session: &Session, stop: &Cancel, started: Instant) -> Result<Finished, SessionError> {
    let err = |e: &dyn std::fmt::Display| SessionError(e.to_string());
    let demo = &analogy.demo;
    let recorder = if session.sinks.is_empty() {
        None
    } else {
        let layout = Layout::Analogy { restarts: demo.rina.restarts, hand: analogy.hand.is_some() };
        let estimate = recording_estimate(analogy, &session.record);
        Some(Recorder::start(session.sinks, "dina", layout, estimate).map_err(|e| err(&e))?)
    };
    let rec = RunRecording {
        recorder: recorder.as_ref(),
        view: std::sync::Arc::new(view_of(analogy)),
        options: session.record,
        pool: session.pool,
    };
    if let Some(r) = &recorder {
        rec.setup(analogy);
        record_provenance(r, session, analogy).map_err(|e| err(&e))?;
    }
    let recorded = rec.run(analogy, stop);
    if let Some(failure) = recorder.as_ref().and_then(|r| r.failure()) {
        // Closing may fail too; the disk's state is the news.
        if let Some(r) = recorder {
            let _ = r.finish();
        }
        return Err(SessionError(format!("{failure}; the optimisation stopped at step {}", recorded.last_step)));
    }
    let outcome = match recorded.outcome {
        Ok(o) => o,
        Err(e) => {
            if let Some(r) = recorder {
                let _ = r.finish();
            }
            return Err(SessionError(e));
        }
    };
    for w in &outcome.warnings {
        rec.event(demo.rina.restarts, 0, Level::Warn, w.clone());
    }
    let interrupted_at = stop.is_cancelled().then_some(recorded.last_step);
    if let Some(step) = interrupted_at {
        rec.event(demo.rina.restarts, 0, Level::Warn, format!("interrupted at step {step}"));
    }
    rec.results(analogy, &outcome);
    let total_ms = started.elapsed().as_secs_f64() * 1000.0;
    let report = Report::new(analogy, &outcome, session.target_name, interrupted_at.is_some(), total_ms);
    let report_json = report.to_json();
    if let Some(r) = recorder {
        r.send(document(paths::RESULT, format!("# result\n```json\n{report_json}\n```\n")));
        r.finish().map_err(|e| err(&e))?;
    }
    Ok(Finished { outcome, report_json, report, losses: recorded.losses, interrupted_at })
}

/// What ran, on what (`provenance`), and everything `dina replay` needs to run it again: the
/// settings and the input files (`inputs/replay`).
fn record_provenance(r: &Recorder, session: &Session, analogy: &Analogy) -> Result<(), SessionError> {
    let demo = &analogy.demo;
    let run_settings = serde_json::json!({
        "seed": demo.interface.seed,
        "interface": { "samples": demo.interface.samples },
        "objective": &demo.objective,
        "rina": &demo.rina,
        "dina": analogy.hand.as_ref().map(|_| &demo.dina),
        "anchor_transform": rows::of(demo.anchor.transform()),
        "source_transform": rows::of(&demo.source.transform),
        "target_transform": rows::of(&session.target.transform),
        "score": analogy.options.score,
        "weld_tolerance": analogy.options.weld_tolerance,
        "ibs_every": session.record.ibs_every,
        "ibs_samples": session.record.ibs_samples,
        "record_every": session.record.record_every,
    });
    let inputs = [
        ("demo", demo.path.display().to_string()),
        ("anchor", demo.anchor.name()),
        ("source", demo.source.mesh.name()),
        ("target", session.target_name.to_string()),
    ];
    r.send(document(paths::PROVENANCE, super::provenance::document(&inputs, &run_settings)));
    let bundle = Bundle::pack(demo, session.target, session.target_name, analogy.options.weld_tolerance)
        .map_err(|e| SessionError(e.to_string()))?;
    r.send(document(paths::REPLAY_PLAN, bundle.to_json()));
    Ok(())
}

/// About how many bytes a run's recording takes, at most: measured sizes of each kind of message
/// (a RINA step's pose and ITF points, a DINA step's hand vertices and normals, one recorded
/// IBS per thousand samples), times how many the settings record, plus the demo's meshes and
/// the input files the replay plan carries.
pub fn recording_estimate(analogy: &Analogy, o: &RecordOptions) -> u64 {
    let d = &analogy.demo;
    let itf = analogy.setup.itf_points().0.len() as u64;
    let rina_steps = (d.rina.restarts * d.rina.iterations).div_ceil(o.record_every) as u64;
    let dina_steps = analogy.deformable_iterations().div_ceil(o.record_every) as u64;
    let hand_vertices = analogy.hand.as_ref().map_or(0, |h| h.model.rest.vertices.len()) as u64;
    let ibs = if o.ibs_every == 0 {
        0
    } else {
        (d.rina.restarts * d.rina.iterations.div_ceil(o.ibs_every)
            + analogy.deformable_iterations().div_ceil(o.ibs_every)
            + 2) as u64
    };
    let s = &analogy.setup;
    let meshes = [&s.anchor, &s.source, &s.target]
        .iter()
        .map(|m| (m.vertices.len() * 24 + m.triangles.len() * 12) as u64)
        .sum::<u64>();
    let files = [&s.anchor, &s.source, &s.target].iter().map(|m| m.vertices.len() as u64 * 80).sum::<u64>();
    rina_steps * (600 + itf * 16)
        + dina_steps * (600 + itf * 16 + hand_vertices * 24)
        + ibs * (o.ibs_samples as u64 * 130)
        + meshes * 2
        + files
        + (1 << 20)
}
