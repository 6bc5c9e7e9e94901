//! One analogy run into its recording, written once for `dina run`, `dina replay`, `dina eval
//! --record-pairs` and the Python package: the recording opened before the work (sized by an
//! estimate), the timeless scene, the provenance and the replay plan, the optimisers followed
//! step by step ([`crate::pipeline::run`], with the recording one of its followers), the
//! results, the report document, and the recording closed.

use super::bridge::{document, LossLog, LossSample, RecordOptions, RunRecording};
use super::{paths, Sink};
use crate::cancel::Cancel;
use crate::demo::bundle::Bundle;
use crate::demo::Object;
use crate::geometry::transform::rows;
use crate::pipeline::run::{Follower, Progress, RunContext, RunError, RunOutput};
use crate::pipeline::Analogy;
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

/// Runs `analogy` (prepared from `session.target`) with the progress bar, the loss log and, with
/// sinks, the recording following it; stops at the next step once `cancel` is set. `started` is
/// when the caller began (the report's total). Returns the run and every loss value with the
/// entity path and step the recording uses.
pub fn run(
    analogy: &Analogy,
    session: &Session,
    cancel: &Cancel,
    started: Instant,
) -> Result<(RunOutput, Vec<LossSample>), RunError> {
    let mut progress = Progress::new(analogy);
    let mut losses = LossLog::new(analogy);
    let mut recording = match session.sinks {
        [] => None,
        sinks => {
            let estimate = recording_estimate(analogy, &session.record);
            let r = RunRecording::open(analogy, sinks, session.record, estimate, cancel)
                .map_err(|e| RunError::Begin(e.into()))?;
            record_provenance(&r, session, analogy).map_err(|e| RunError::Begin(e.into()))?;
            Some(r)
        }
    };
    let mut followers: Vec<&mut dyn Follower> = vec![&mut progress, &mut losses];
    if let Some(r) = recording.as_mut() {
        followers.push(r);
    }
    let context = RunContext { target_name: session.target_name, pool: session.pool, started };
    let finished = crate::pipeline::run::run(analogy, &mut followers, cancel, context)?;
    Ok((finished, losses.losses))
}

/// What ran, on what (`provenance`), and everything `dina replay` needs to run it again: the
/// settings and the input files (`inputs/replay`).
fn record_provenance(
    r: &RunRecording,
    session: &Session,
    analogy: &Analogy,
) -> Result<(), crate::demo::bundle::BundleError> {
    let demo = &analogy.demo;
    let run_settings = serde_json::json!({
        "variant": analogy.options.variant.base_spec(),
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
    let variant = analogy.options.variant.base_spec();
    let bundle = Bundle::pack(demo, session.target, session.target_name, analogy.options.weld_tolerance, &variant)?;
    r.send(document(paths::REPLAY_PLAN, bundle.to_json()));
    Ok(())
}

/// About how many bytes a run's recording takes, at most: measured sizes of each kind of message
/// (a RINA step's pose and ITF points, a DINA step's hand vertices and normals, one recorded
/// IBS per thousand samples, a step's force arrows and joint angles), times how many the
/// settings record, plus the demo's meshes, the restarts' copies of the anchor and the target,
/// the loss landscapes and the input files the replay plan carries.
pub fn recording_estimate(analogy: &Analogy, o: &RecordOptions) -> u64 {
    let d = &analogy.demo;
    let itf = analogy.setup.itf_points().0.len() as u64;
    let rina_steps = (d.rina.restarts * d.rina.iterations).div_ceil(o.record_every) as u64;
    let dina_steps = analogy.deformable_iterations().div_ceil(o.record_every) as u64;
    let hand_vertices = analogy.hand.as_ref().map_or(0, |h| h.model.rest.vertices.len()) as u64;
    // The results' two, and those at the iterations.
    let ibs = 2 + if o.ibs_every == 0 {
        0
    } else {
        (d.rina.restarts * d.rina.iterations.div_ceil(o.ibs_every)
            + analogy.deformable_iterations().div_ceil(o.ibs_every)) as u64
    };
    let s = &analogy.setup;
    let meshes = [&s.anchor, &s.source, &s.target]
        .iter()
        .map(|m| (m.vertices.len() * 24 + m.triangles.len() * 12) as u64)
        .sum::<u64>();
    let files = [&s.anchor, &s.source, &s.target].iter().map(|m| m.vertices.len() as u64 * 80).sum::<u64>();
    // A step's arrows: one per ITF point (24 bytes), and the few penetrating points.
    let (rina_forces, dina_forces) = match o.forces_every {
        0 => (0, 0),
        k => (
            ((d.rina.restarts * d.rina.iterations).div_ceil(k) + 1) as u64,
            (analogy.deformable_iterations().div_ceil(k) + 1) as u64,
        ),
    };
    let dina_itf = analogy.setup.dina_itf_points().0.len() as u64;
    let dofs = analogy.hand.as_ref().map_or(0, |h| h.model.dofs.len()) as u64;
    let restart_meshes = d.rina.restarts as u64 * (meshes / 3) * 2;
    let landscapes = 2 * (18 * o.landscape as u64 * 16 + (o.landscape * o.landscape) as u64 * 3 + 4096);
    rina_steps * (600 + itf * 16)
        + dina_steps * (600 + itf * 16 + hand_vertices * 24 + dofs * 40)
        + rina_forces * (1200 + itf * 24)
        + dina_forces * (1200 + dina_itf * 24)
        + restart_meshes
        + landscapes
        + ibs * (o.ibs_samples as u64 * 130)
        + meshes * 2
        + files
        + (1 << 20)
}
