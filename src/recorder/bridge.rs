//! A running analogy's recording: [`RunRecording`] follows the run ([`crate::pipeline::run`]),
//! turning the optimisers' events into recorder messages, and computes the per-iteration IBS on
//! the rayon pool (off the optimiser's own work); [`LossLog`] keeps every loss value as the
//! recording holds it, for `dina replay`. The optimiser waits when the recorder is behind:
//! nothing is dropped.

use super::paths;
use super::scene::RinaView;
use super::{Layout, Level, Message, Recorder, RecorderError, Sink};
use crate::analogy::{AnalogySetup, HandSetup};
use crate::cancel::Cancel;
use crate::distance::SurfaceDistance;
use crate::geometry::order::{evenly_strided, evenly_strided_indices};
use crate::geometry::pose::RigidPose;
use crate::geometry::{Point3, Vector3};
use crate::interface::{compute_ibs_near, Ibs, IbsBase};
use crate::objective::articulated::{on_surface, SurfacePoint};
use crate::optimise::{DinaSnapshot, Snapshot};
use crate::pipeline::run::{Follower, RunError, RunEvent, Timeline};
use crate::pipeline::{Analogy, Outcome};
use std::sync::{Arc, OnceLock};

/// What the recording shows besides the optimiser's steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecordOptions {
    /// The IBS of the current interaction every K-th iteration (0: never, the default: neither
    /// L_ITF nor L_PEN uses it, and each costs about 20 ms of CPU, some forty optimiser
    /// iterations). The IBS of the results is always recorded.
    pub ibs_every: usize,
    /// Samples per object of the recorded IBS, at the iterations and at the results.
    pub ibs_samples: usize,
    /// Record every K-th iteration (1: all).
    pub record_every: usize,
    /// The force arrows every K-th iteration (0: never).
    pub forces_every: usize,
    /// Samples per side of the loss landscape at the results (0: none, the default: it costs
    /// about as much as the rest of the recording; [`LANDSCAPE_SAMPLES`] when asked for).
    pub landscape: usize,
    /// The view the recording opens on.
    pub first_view: super::messages::FirstView,
}

impl Default for RecordOptions {
    fn default() -> Self {
        Self {
            ibs_every: 0,
            ibs_samples: 1200,
            record_every: 1,
            forces_every: 10,
            landscape: 0,
            first_view: Default::default(),
        }
    }
}

/// Samples per side of the loss landscape when it is asked for without a number.
pub const LANDSCAPE_SAMPLES: usize = 21;

/// One loss value as recorded: entity (absolute path), step, value.
pub type LossSample = (String, i64, f64);

/// Every loss value of a run with the entity path and step the recording uses (whether or not
/// the run is recorded): what `dina replay` compares.
pub struct LossLog {
    timeline: Timeline,
    pub losses: Vec<LossSample>,
}

impl LossLog {
    pub fn new(analogy: &Analogy) -> Self {
        Self { timeline: Timeline::of(analogy), losses: Vec::new() }
    }

    fn keep(&mut self, entity: &dyn Fn(&str) -> String, step: i64, t: &crate::objective::LossTerms) {
        for (name, v) in super::scene::loss_values(entity, t) {
            self.losses.push((paths::absolute(&name), step, v));
        }
    }
}

impl Follower for LossLog {
    fn event(&mut self, _analogy: &Analogy, event: &RunEvent) {
        match event {
            RunEvent::RinaIteration(s) => {
                let step = self.timeline.step(s.restart, s.iteration);
                self.keep(&|t| paths::restart_loss(s.restart, t), step, &s.terms);
            }
            RunEvent::DinaIteration(s) => self.keep(&paths::dina_loss, self.timeline.dina_step(s.iteration), &s.terms),
            RunEvent::RestartBegins(..) | RunEvent::RestartEnds(_) | RunEvent::Optimised(_) => {}
        }
    }
}

/// How the analogy is shown (the ITF points L_ITF uses, the timeline's layout).
pub fn view_of(analogy: &Analogy) -> RinaView {
    let setup = &analogy.setup;
    let (points, demo) = setup.itf_points();
    RinaView {
        itf_points: points.to_vec(),
        itf_demo: demo.to_vec(),
        dina_itf_demo: setup.dina_itf_points().1.to_vec(),
        timeline: Timeline::of(analogy),
        hand_triangles: analogy.hand.as_ref().map(|h| Arc::new(h.model.rest.triangles.clone())),
        radius: (anchor_size(setup) * 0.006) as f32,
        force_scale: super::why::forces::scale(anchor_size(setup), largest_point_gradient(analogy)),
    }
}

fn anchor_size(setup: &AnalogySetup) -> f64 {
    setup.anchor.bounds().map(|(l, h)| (h - l).norm()).unwrap_or(0.1)
}

/// The largest gradient one point can have in RINA's or DINA's objective: its weight times the
/// largest per-point weight (the force arrows' common scale).
fn largest_point_gradient(analogy: &Analogy) -> f64 {
    let w = analogy.setup.objective().weights;
    let mut largest = w.itf.max(w.pen).max(w.pen * w.lambda);
    if let Some(hand) = &analogy.hand {
        let d = analogy.dina_objective(hand);
        let top = d.itf_weight.iter().copied().fold(0.0, f64::max);
        largest = largest.max(d.weights.itf * top).max(d.weights.pen).max(d.weights.pen * d.weights.lambda);
    }
    largest
}

/// A run's recording: where it goes and what it shows. It opens before the run and closes at
/// its end, on success or failure.
pub struct RunRecording {
    /// `None` once closed.
    recorder: Option<Recorder>,
    view: Arc<RinaView>,
    options: RecordOptions,
    /// The run's token: IBS jobs still queued when it is set are dropped, not waited for.
    cancel: Cancel,
    /// Holds the recording open until the IBS jobs are done.
    pending: Option<crossbeam::sync::WaitGroup>,
    dina_begun: bool,
    /// DINA's losses and joint angles at its recorded iterations not sent yet: they go as
    /// columns ([`super::scene::ScalarColumns`]) once DINA's iterations are over or they have
    /// waited [`SERIES_WAIT`] since `dina_series_since`.
    dina_series: super::scene::ScalarColumns,
    dina_series_since: Option<std::time::Instant>,
    /// The target's samples tetrahedralised once, for every recorded IBS (built by the first
    /// one; `None` if that failed, and each then builds its own).
    ibs_base: Arc<OnceLock<Option<IbsBase>>>,
    /// The cameras on the results, once they are shown (`None` before).
    cameras: Option<Vec<(&'static str, super::Eye)>>,
}

impl RunRecording {
    /// Opens the recording of `analogy` to `sinks` (sized by `estimate` bytes) with its timeless
    /// scene.
    pub fn open(
        analogy: &Analogy,
        sinks: &[Sink],
        options: RecordOptions,
        estimate: u64,
        cancel: &Cancel,
    ) -> Result<Self, RecorderError> {
        let layout = Layout::Analogy {
            restarts: analogy.demo.rina.restarts,
            hand: analogy.hand.is_some(),
            joint_groups: analogy.hand.as_ref().map_or(0, |h| super::why::joints::group_mask(&h.model)),
            landscape: options.landscape > 0,
            first: options.first_view,
            step: analogy.options.variant.articulated_name(),
        };
        let recording = Self {
            recorder: Some(Recorder::start(sinks, "dina", layout, estimate)?),
            view: Arc::new(view_of(analogy)),
            options,
            cancel: cancel.clone(),
            pending: Some(crossbeam::sync::WaitGroup::new()),
            dina_begun: false,
            dina_series: Default::default(),
            dina_series_since: None,
            ibs_base: Arc::default(),
            cameras: None,
        };
        recording.setup(analogy);
        Ok(recording)
    }

    pub fn send(&self, message: Message) {
        if let Some(r) = &self.recorder {
            r.send(message);
        }
    }

    /// The timeless context: the demo, the target, the anchor's mesh at step 0.
    fn setup(&self, analogy: &Analogy) {
        let s = &analogy.setup;
        for m in self.view.setup_messages(&s.anchor, &s.source, &s.target, &s.demo) {
            self.send(m);
        }
        let mut timeless = vec![Message::Clock(crate::recorder::Clock::Static)];
        timeless.extend(super::why::legend::messages(
            &self.view.scales(&s.demo),
            &self.legend_notes(analogy.options.variant.articulated_name()),
        ));
        if let Some(hand) = &analogy.hand {
            timeless.extend(super::why::joints::styles(&hand.model));
        }
        self.send(Message::Batch(timeless));
    }

    /// The legend's words on the arrows, the contact colours and the joints (at the result of
    /// `step`, DINA or what replaces it).
    fn legend_notes(&self, step: &str) -> String {
        use super::why::forces::{ITF_COLOR, PEN_COLOR};
        let hex = |c: [u8; 3]| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
        let every = self.options.forces_every;
        let forces = if every == 0 {
            "- **forces**: not recorded (`--forces-every 0`)\n".to_string()
        } else {
            format!(
                "- **forces** (`world/forces`, every {every}th iteration): each arrow is a point's pull or push on the anchor, the negative gradient of its own term; blue ({}) an ITF point (L_ITF), red ({}) a penetrating point (L_PEN). Length: {:.1} mm per unit of gradient (a point of L_ITF at weight 1 pulls with 1 unit)\n",
                hex(ITF_COLOR),
                hex(PEN_COLOR),
                self.view.force_scale * 1000.0
            )
        };
        format!(
            "{forces}- **joints at a limit** (`world/joints_at_limit`, {step}'s result): red points, labelled\n\n{}",
            super::scene::contact_legend()
        )
    }

    /// Whether the force arrows are shown at this iteration (of a restart or of DINA).
    fn shows_forces(&self, iteration: usize) -> bool {
        let k = self.options.forces_every;
        k > 0 && iteration.is_multiple_of(k)
    }

    /// The force arrows at `pose` of RINA's objective, or of DINA's.
    fn forces(&self, clock: Message, forces: &[crate::objective::PointForce]) {
        let mut batch = vec![clock];
        batch.extend(super::why::forces::arrows(forces, self.view.force_scale, self.view.radius() * 0.5));
        self.send(Message::Batch(batch));
    }

    pub fn log(&self, step_restart: usize, iteration: usize, level: Level, text: String) {
        self.send(self.view.event(step_restart, iteration, level, text));
    }

    /// An IBS job on the rayon pool; its message is sent when it is done.
    fn ibs_job(&self, message: Box<dyn FnOnce() -> Option<Message> + Send>) {
        let (Some(r), Some(pending)) = (&self.recorder, &self.pending) else { return };
        let (tx, done, cancel) = (r.sender(), pending.clone(), self.cancel.clone());
        rayon::spawn(move || {
            // After an interruption, pending IBS work is dropped, not waited for.
            if !cancel.is_cancelled() {
                if let Some(m) = message() {
                    let _ = tx.send(m);
                }
            }
            drop(done);
        });
    }

    fn restart_begins(&self, k: usize, pose: &RigidPose) {
        let axis = pose.rotation.axis().map(|a| a.into_inner()).unwrap_or_else(Vector3::x);
        self.log(
            k,
            0,
            Level::Info,
            format!(
                "restart {k} begins: rotation {:.1} deg about [{:.2}, {:.2}, {:.2}]",
                pose.rotation.angle().to_degrees(),
                axis.x,
                axis.y,
                axis.z
            ),
        );
    }

    fn rina_iteration(&mut self, setup: &AnalogySetup, s: &Snapshot) {
        let (view, o) = (&self.view, self.options);
        if !s.iteration.is_multiple_of(o.record_every) {
            return;
        }
        self.send(view.iteration(s));
        if let Some(forces) = s.forces.as_deref().filter(|_| self.shows_forces(s.iteration)) {
            self.forces(view.clock_at(s.restart, s.iteration), forces);
        }
        if o.ibs_every > 0 && s.iteration.is_multiple_of(o.ibs_every) {
            let (view, clip, (restart, iteration)) = (view.clone(), ibs_clip(setup), (s.restart, s.iteration));
            let (a, b) = ibs_inputs(setup, &s.pose, o.ibs_samples);
            let base = self.ibs_base.clone();
            self.ibs_job(Box::new(move || {
                recorded_ibs(&base, &a, &b, clip).map(|ibs| view.ibs(restart, iteration, &ibs, &a, clip))
            }));
        }
    }

    fn dina_iteration(&mut self, analogy: &Analogy, hand: &HandSetup, s: &DinaSnapshot) {
        let (setup, o) = (&analogy.setup, self.options);
        if !s.iteration.is_multiple_of(o.record_every) {
            return;
        }
        if !self.dina_begun {
            self.dina_begun = true;
            self.send(self.view.dina_event(
                s.iteration,
                Level::Info,
                format!(
                    "{} begins from {}: the hand's pose and joint angles are optimised together ({} joint angles)",
                    analogy.options.variant.articulated_name(),
                    analogy.options.variant.articulated_start(analogy.demo.dina.starts),
                    hand.model.dofs.len()
                ),
            ));
            let mut limits = vec![self.view.dina_clock_at(s.iteration)];
            limits.extend(super::why::joints::limits(&hand.model));
            self.send(Message::Batch(limits));
        }
        let itf_world: Vec<_> = hand.itf.iter().map(|p| on_surface(&hand.model.rest, &s.vertices, p)).collect();
        self.send(self.view.dina_iteration(s, &itf_world));
        let log_time = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos().min(i64::MAX as u128) as i64);
        let at = [self.view.dina_step(s.iteration), s.iteration as i64, log_time];
        let angles = super::why::joints::angle_values(&hand.model, &s.pose.articulation);
        for (entity, value) in super::scene::loss_values(paths::dina_loss, &s.terms).into_iter().chain(angles) {
            self.dina_series.push(entity, at, value);
        }
        // Several DINA starts pass their kept iterations on at once; a single one streams them
        // as they come, and a live plot then lags them by SERIES_WAIT at most.
        if self.dina_series_since.get_or_insert_with(std::time::Instant::now).elapsed() >= SERIES_WAIT {
            self.send_dina_series();
        }
        if let Some(forces) = s.forces.as_deref().filter(|_| self.shows_forces(s.iteration)) {
            self.forces(self.view.dina_clock_at(s.iteration), forces);
        }
        if o.ibs_every > 0 && s.iteration.is_multiple_of(o.ibs_every) {
            let (view, clip, iteration) = (self.view.clone(), ibs_clip(setup), s.iteration);
            let (a, b) = dina_ibs_inputs(setup, hand, &s.vertices, o.ibs_samples);
            let base = self.ibs_base.clone();
            self.ibs_job(Box::new(move || {
                recorded_ibs(&base, &a, &b, clip).map(|ibs| view.dina_ibs(iteration, &ibs, &a, clip))
            }));
        }
    }

    fn restart_ends(&self, result: &crate::optimise::RestartResult) {
        self.log(
            result.restart,
            result.iterations.saturating_sub(1),
            Level::Info,
            format!(
                "restart {} ends ({:?}): total {:.5} (L_ITF {:.5}, L_PEN {:.5}), best at iteration {}",
                result.restart,
                result.stopped,
                result.terms.total,
                result.terms.itf,
                result.terms.pen,
                result.best_iteration
            ),
        );
    }

    /// DINA's gathered series, as columns.
    fn send_dina_series(&mut self) {
        for m in self.dina_series.take() {
            self.send(m);
        }
        self.dina_series_since = None;
    }

    /// Waits for the IBS jobs still running.
    fn settle(&mut self) {
        if let Some(p) = self.pending.take() {
            p.wait();
        }
    }
}

impl Follower for RunRecording {
    fn event(&mut self, analogy: &Analogy, event: &RunEvent) {
        match event {
            RunEvent::RestartBegins(k, pose) => self.restart_begins(*k, pose),
            RunEvent::RinaIteration(s) => self.rina_iteration(&analogy.setup, s),
            RunEvent::DinaIteration(s) => {
                if let Some(h) = &analogy.hand {
                    self.dina_iteration(analogy, h, s);
                }
            }
            RunEvent::RestartEnds(r) => self.restart_ends(r),
            // A recording that has failed shows no results (as `results` is not called then).
            RunEvent::Optimised(unscored) if self.failure().is_none() => {
                self.send_dina_series();
                self.show_results(analogy, unscored)
            }
            RunEvent::Optimised(_) => self.send_dina_series(),
        }
    }

    fn failure(&self) -> Option<String> {
        self.recorder.as_ref().and_then(|r| r.failure())
    }

    fn forces_every(&self) -> usize {
        forces_every(self.options.record_every, self.options.forces_every)
    }

    fn optimiser_done(&mut self) {
        // Whatever DINA recorded, also when the run stopped before its results.
        self.send_dina_series();
        self.settle();
    }

    fn results(&mut self, analogy: &Analogy, outcome: &Outcome, interrupted_at: Option<i64>) {
        let restarts = analogy.demo.rina.restarts;
        for w in &outcome.warnings {
            self.log(restarts, 0, Level::Warn, w.clone());
        }
        if let Some(step) = interrupted_at {
            self.log(restarts, 0, Level::Warn, format!("interrupted at step {step}"));
        }
        if self.cameras.is_none() {
            self.show_results(analogy, outcome);
        }
        self.send(document(paths::SCORES, scores_markdown(outcome, analogy.options.variant.articulated_name())));
        if let Some(cameras) = self.cameras.take() {
            self.send(Message::Cameras(cameras));
        }
    }

    fn end(&mut self, end: Result<&str, &RunError>) -> Result<(), crate::pipeline::run::FollowerError> {
        self.settle();
        match end {
            Ok(report_json) => self.send(document(paths::RESULT, result_document(report_json))),
            Err(RunError::Optimiser(e)) => self.log(self.view.timeline.restarts, 0, Level::Error, e.clone()),
            Err(_) => {}
        }
        match self.recorder.take() {
            Some(r) => r.finish().map(|_| ()).map_err(Into::into),
            None => Ok(()),
        }
    }
}

impl RunRecording {
    /// Everything the recording shows of the results but their scores, and the cameras on
    /// them (sent with the scores): from the outcome before it is scored, while it is.
    fn show_results(&mut self, analogy: &Analogy, outcome: &Outcome) {
        let mut cameras = self.record_results(analogy, outcome);
        self.record_why(analogy, outcome);
        let bounds = analogy.setup.target.bounds().unwrap_or_default();
        cameras.push((paths::RESTARTS, super::why::restarts::eye(outcome.rina.restarts.len(), bounds)));
        self.cameras = Some(cameras);
    }

    /// The results in the recording: RINA's chosen pose one step after the last restart, with
    /// its IBS; DINA's hand one step after its last iteration, with its IBS.
    fn record_results(&self, analogy: &Analogy, outcome: &Outcome) -> Vec<(&'static str, super::Eye)> {
        let (view, setup) = (&self.view, &analogy.setup);
        let end = analogy.demo.rina.restarts;
        let best = outcome.rina.best();
        let shown = self.results_shown(analogy, outcome);
        self.send(view.result(&Snapshot {
            restart: end,
            iteration: 0,
            pose: best.pose,
            terms: best.terms,
            itf_distance: shown.rina_itf_distance,
            forces: None,
        }));
        // Contact at the result against the demo's (the contact metric's sets), and the scores.
        let radius = view.radius() * 0.8;
        self.send(Message::Batch(vec![
            Message::Clock(crate::recorder::Clock::Static),
            super::scene::contact_points(
                paths::DEMO_CONTACT,
                &setup.anchor.vertices,
                &shown.demo_contact,
                &shown.demo_contact,
                radius,
            ),
        ]));
        self.send(Message::Batch(vec![
            view.clock_at(end, 0),
            super::scene::contact_points(
                paths::CONTACT,
                &shown.rina_vertices,
                &shown.rina_contact,
                &shown.demo_contact,
                radius,
            ),
        ]));
        let cameras = vec![(paths::DEMO, shown.demo_eye), (paths::WORLD, shown.world_eye)];
        // The winner, marked where it reached its best in the per-restart plot.
        self.send(Message::Batch(vec![
            Message::Clock(crate::recorder::Clock::Static),
            Message::MarkerSeries { entity: paths::CHOSEN.into(), name: format!("chosen: restart {}", best.restart) },
            view.clock_at(best.restart, best.best_iteration),
            Message::Scalar { entity: paths::CHOSEN.into(), value: best.terms.total },
        ]));
        // Every restart's final total, one bar each (a restart that never ran: 0).
        let finals: Vec<f64> =
            outcome.rina.restarts.iter().map(|x| if x.terms.total.is_finite() { x.terms.total } else { 0.0 }).collect();
        self.send(Message::Batch(vec![
            view.clock_at(end, 0),
            Message::Bars { entity: paths::RINA_FINAL.into(), values: finals },
        ]));
        self.send(view.event(
            end,
            0,
            Level::Info,
            format!(
                "best restart chosen: {} (total {:.5}, L_ITF {:.5}, L_PEN {:.5})",
                best.restart, best.terms.total, best.terms.itf, best.terms.pen
            ),
        ));
        let clip = ibs_clip(setup);
        if let Some((ibs, a)) = &shown.rina_ibs {
            self.send(view.result_ibs(None, ibs, a, clip));
        }
        let Some(dina) = shown.dina else { return cameras };
        let d = outcome.dina.as_ref().expect("DINA's views are made only from its result");
        self.send(view.dina_result(&dina.snapshot, &dina.itf_world));
        self.send(Message::Batch(vec![
            view.dina_clock_at(d.iterations),
            super::scene::contact_points(
                paths::CONTACT,
                &dina.snapshot.vertices,
                &dina.contact,
                &shown.demo_contact,
                radius,
            ),
        ]));
        self.send(view.dina_event(
            d.iterations,
            Level::Info,
            format!(
                "{} ends: best at iteration {}, total {:.5} -> {:.5} (L_ITF {:.5} -> {:.5}, L_PEN {:.5} -> {:.5})",
                analogy.options.variant.articulated_name(),
                d.best_iteration,
                d.start_terms.total,
                d.terms.total,
                d.start_terms.itf,
                d.terms.itf,
                d.start_terms.pen,
                d.terms.pen
            ),
        ));
        if let Some((ibs, a)) = &dina.ibs {
            self.send(view.result_ibs(Some(d.iterations), ibs, a, clip));
        }
        cameras
    }

    /// What [`Self::record_results`] shows, computed in four independent parts side by side:
    /// the scoring it overlaps is mostly one sequential Delaunay, which leaves a core free.
    fn results_shown(&self, analogy: &Analogy, outcome: &Outcome) -> ResultsShown {
        use crate::metrics::{contact_vertices, CONTACT_THRESHOLD};
        let (setup, o) = (&analogy.setup, self.options);
        let best = outcome.rina.best();
        let clip = ibs_clip(setup);
        let contact_points = |vertices: &[Point3<f64>], contact: &[bool]| -> Vec<Point3<f64>> {
            vertices.iter().zip(contact).filter(|(_, &c)| c).map(|(p, _)| *p).collect()
        };
        // The cameras, each on its interaction's contact, from where most of it is seen: the
        // demo's on its hand and source, the analogy's on the final result.
        let demo = || {
            let demo_contact =
                contact_vertices(&setup.anchor.vertices, &SurfaceDistance::new(&setup.source), CONTACT_THRESHOLD);
            let eye = super::eye::contact_eye(
                &setup.anchor,
                &setup.source,
                &contact_points(&setup.anchor.vertices, &demo_contact),
            )
            .unwrap_or_else(|| super::scene::camera(&setup.anchor.vertices, &setup.source.vertices));
            (demo_contact, eye)
        };
        let rina = || {
            let objective = setup.objective();
            let itf_distance =
                objective.evaluate(&best.pose, &mut crate::objective::Hints::new(&objective)).itf_distance;
            let vertices = analogy.rina_mesh(&best.pose).vertices;
            let contact = contact_vertices(&vertices, &setup.target_surface, CONTACT_THRESHOLD);
            let (a, b) = ibs_inputs(setup, &best.pose, o.ibs_samples);
            let ibs = recorded_ibs(&self.ibs_base, &a, &b, clip).map(|ibs| (ibs, a));
            (itf_distance, vertices, contact, ibs)
        };
        let world_eye = || {
            let final_mesh = analogy.final_mesh(outcome);
            let final_contact = contact_vertices(&final_mesh.vertices, &setup.target_surface, CONTACT_THRESHOLD);
            super::eye::contact_eye(&final_mesh, &setup.target, &contact_points(&final_mesh.vertices, &final_contact))
                .unwrap_or_else(|| super::scene::camera(&final_mesh.vertices, &setup.target.vertices))
        };
        let dina = || {
            let (hand, d) = (analogy.hand.as_ref()?, outcome.dina.as_ref()?);
            let objective = analogy.dina_objective(hand);
            let eval =
                objective.evaluate(&d.pose, &mut crate::objective::articulated::ArticulatedHints::new(&objective));
            let itf_world = hand.itf.iter().map(|p| on_surface(&hand.model.rest, &eval.vertices, p)).collect();
            let snapshot = DinaSnapshot {
                iteration: d.iterations,
                pose: d.pose.clone(),
                terms: eval.terms,
                itf_distance: eval.itf_distance,
                vertices: eval.vertices,
                forces: None,
            };
            let contact = contact_vertices(&snapshot.vertices, &setup.target_surface, CONTACT_THRESHOLD);
            let (a, b) = dina_ibs_inputs(setup, hand, &snapshot.vertices, o.ibs_samples);
            let ibs = recorded_ibs(&self.ibs_base, &a, &b, clip).map(|ibs| (ibs, a));
            Some(DinaShown { snapshot, itf_world, contact, ibs })
        };
        let (((demo_contact, demo_eye), world_eye), ((rina_itf_distance, rina_vertices, rina_contact, rina_ibs), dina)) =
            rayon::join(|| rayon::join(demo, world_eye), || rayon::join(rina, dina));
        ResultsShown {
            rina_itf_distance,
            demo_contact,
            demo_eye,
            world_eye,
            rina_vertices,
            rina_contact,
            rina_ibs,
            dina,
        }
    }
}

/// The results' views before they are sent ([`RunRecording::results_shown`]).
struct ResultsShown {
    rina_itf_distance: Vec<f64>,
    demo_contact: Vec<bool>,
    demo_eye: super::Eye,
    world_eye: super::Eye,
    rina_vertices: Vec<Point3<f64>>,
    rina_contact: Vec<bool>,
    /// RINA's result's IBS with the anchor samples it was built from.
    rina_ibs: Option<(Ibs, Vec<Point3<f64>>)>,
    dina: Option<DinaShown>,
}

/// DINA's result as shown: its snapshot, ITF points (world), contact and IBS.
struct DinaShown {
    snapshot: DinaSnapshot,
    itf_world: Vec<Point3<f64>>,
    contact: Vec<bool>,
    ibs: Option<(Ibs, Vec<Point3<f64>>)>,
}

impl RunRecording {
    /// The "why" views of the results: the forces at RINA's and DINA's results, every restart
    /// beside the target, the loss landscapes, and the joints DINA left at a limit.
    fn record_why(&self, analogy: &Analogy, outcome: &Outcome) {
        use super::why;
        use crate::objective::landscape::{landscape, HeldArticulation, Ranges};
        let (view, setup, o) = (&self.view, &analogy.setup, self.options);
        let (end, best) = (analogy.demo.rina.restarts, outcome.rina.best());
        if o.forces_every > 0 {
            self.forces(view.clock_at(end, 0), &setup.objective().forces(&best.pose));
        }
        let mut timeless = vec![Message::Clock(crate::recorder::Clock::Static)];
        timeless.extend(why::restarts::scene(
            &setup.anchor,
            &setup.target,
            &outcome.rina.restarts,
            best.restart,
            view.radius() * 2.0,
        ));
        self.send(Message::Batch(timeless));
        if o.landscape > 0 {
            let moves: Vec<_> =
                outcome.rina.restarts.iter().filter(|r| !r.never_ran()).map(|r| (r.initial, r.pose)).collect();
            let ranges = Ranges::covering(&moves, 5f64.to_radians(), 0.005);
            let rina = landscape(&setup.objective(), &best.pose, ranges, o.landscape);
            let mut batch = vec![Message::Clock(crate::recorder::Clock::Static)];
            batch.extend(why::landscape::messages("rina", "RINA's chosen result", &rina));
            self.send(Message::Batch(batch));
        }
        let (Some(hand), Some(d)) = (&analogy.hand, &outcome.dina) else { return };
        let objective = analogy.dina_objective(hand);
        let clock = view.dina_clock_at(d.iterations);
        if o.forces_every > 0 {
            self.forces(clock.clone(), &objective.forces(&d.pose));
        }
        let mut angles = vec![clock.clone()];
        angles.extend(why::joints::angles(&hand.model, &d.pose.articulation));
        angles.extend(why::joints::limits(&hand.model));
        let held = hand.model.dofs_at_limit(&d.pose.articulation, why::joints::AT_LIMIT);
        let frames = crate::hand::kinematics::frames(&hand.model, &d.pose.articulation);
        let pivots: Vec<Point3<f64>> = held
            .iter()
            .filter(|_| !matches!(hand.model.pose_space, crate::hand::PoseSpace::Mano(_)))
            .map(|&(k, _)| d.pose.rigid.apply(&hand.placement.apply(&frames.dof_pivot[k])))
            .collect();
        let marked: Vec<(usize, bool)> = if pivots.is_empty() { Vec::new() } else { held.clone() };
        angles.push(why::joints::held_markers(&hand.model, &marked, &pivots, view.radius() * 1.5));
        self.send(Message::Batch(angles));
        let step = analogy.options.variant.articulated_name();
        if let Some(text) = why::joints::held_text(&hand.model, &held, step) {
            self.send(view.dina_event(d.iterations, Level::Warn, text));
        }
        if o.landscape > 0 {
            let start = outcome.rina.restarts.get(d.from_restart).map_or(best.pose, |r| r.pose);
            let ranges = Ranges::covering(&[(start, d.pose.rigid)], 2f64.to_radians(), 0.002);
            let probe = HeldArticulation::new(&objective, &d.pose.articulation);
            // DINA's objective costs about twenty times RINA's per evaluation (every ITF point,
            // the deformed hand): half the samples along each line.
            let dina = landscape(&probe, &d.pose.rigid, ranges, (o.landscape / 2).max(3) | 1);
            let mut batch = vec![Message::Clock(crate::recorder::Clock::Static)];
            let title = format!("{step}'s result (its articulation held)");
            batch.extend(why::landscape::messages("dina", &title, &dina));
            self.send(Message::Batch(batch));
        }
    }
}

/// The scores of RINA's result and of the articulated one (named `articulated`: DINA's, or the
/// step in its place), markdown, with the contact colours' legend.
fn scores_markdown(outcome: &Outcome, articulated: &str) -> String {
    let line = |name: &str, s: &Option<crate::evaluate::Scores>| match s {
        None => format!("| {name} | not scored | | | | | |\n"),
        Some(s) => {
            let f = |x: Option<f64>| x.map_or("undefined".to_string(), |v| format!("{v:.3}"));
            format!(
                "| {name} | {} | {} | {} | {:.2} | {} | {} |\n",
                f(s.f1),
                f(s.precision),
                f(s.recall),
                s.penetration_cm3,
                s.ibs_difference.map_or("not computed".to_string(), |v| format!("{v:.4}")),
                s.ibs_zhao.map_or("not computed".to_string(), |v| format!("{v:.4}"))
            )
        }
    };
    let mut md = String::from("# Scores against the demo\n\n| result | contact F1 | precision | recall | V (cm^3) | IBS difference | IBS difference [15] |\n|---|---|---|---|---|---|---|\n");
    md += &line("RINA", &outcome.rina_scores);
    if outcome.dina.is_some() {
        md += &line(articulated, &outcome.dina_scores);
    }
    md += "\n";
    md += &super::scene::contact_legend();
    md
}

/// How long DINA's losses and joint angles wait to be sent as columns while its iterations
/// stream: a live plot lags by this at most, about Rerun's own flush tick for files.
const SERIES_WAIT: std::time::Duration = std::time::Duration::from_millis(100);

/// The recorded IBS near anchor samples `a` and the target's `b`, at an iteration or a result, on
/// the run's base of the target's samples (made by the first call); [`compute_ibs_near`] where that
/// cannot be.
fn recorded_ibs(base: &OnceLock<Option<IbsBase>>, a: &[Point3<f64>], b: &[Point3<f64>], clip: f64) -> Option<Ibs> {
    let base = base.get_or_init(|| IbsBase::new(b, clip).ok());
    base.as_ref().and_then(|base| base.ibs_near(a).ok()).or_else(|| compute_ibs_near(a, b, clip).ok())
}

/// The iterations recorded with their arrows: every `record_every`-th that is also a
/// `forces_every`-th, that is every lcm-th (0: none; past `usize`, none).
fn forces_every(record_every: usize, forces_every: usize) -> usize {
    if record_every == 0 || forces_every == 0 {
        return 0;
    }
    let gcd = |mut x: usize, mut y: usize| {
        while y != 0 {
            (x, y) = (y, x % y);
        }
        x
    };
    (record_every / gcd(record_every, forces_every)).checked_mul(forces_every).unwrap_or(0)
}

/// How far from the objects the recorded IBS reaches: a quarter of the target's size.
fn ibs_clip(setup: &AnalogySetup) -> f64 {
    0.25 * setup.target.bounds().map(|(l, h)| (h - l).norm()).unwrap_or(0.1)
}

/// The anchor's samples moved by `pose`, and the target's samples, for an IBS of the current
/// interaction.
fn ibs_inputs(setup: &AnalogySetup, pose: &RigidPose, n: usize) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
    let a = evenly_strided(&setup.demo.anchor_samples.points, n).iter().map(|p| pose.apply(p)).collect();
    (a, evenly_strided(&setup.target_samples, n))
}

/// The anchor's samples on the deformed hand (`vertices`, world), and the target's samples.
fn dina_ibs_inputs(
    setup: &AnalogySetup,
    hand: &HandSetup,
    vertices: &[Point3<f64>],
    n: usize,
) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
    let samples = &setup.demo.anchor_samples;
    let a = evenly_strided_indices(samples.points.len(), n)
        .into_iter()
        .map(|i| {
            let p = SurfacePoint { triangle: samples.triangle[i], barycentric: samples.barycentric[i] };
            on_surface(&hand.model.rest, vertices, &p)
        })
        .collect();
    (a, evenly_strided(&setup.target_samples, n))
}

/// A document message.
pub fn document(entity: &str, markdown: String) -> Message {
    Message::Document { entity: entity.into(), markdown }
}

/// The result document of a run's recording ([`paths::RESULT`]): its report, JSON in a fenced
/// block.
fn result_document(report_json: &str) -> String {
    format!("# result\n```json\n{report_json}\n```\n")
}

/// The report JSON a result document holds (what [`result_document`] wrapped).
pub fn result_report(document: &str) -> Option<&str> {
    document.split_once("```json\n")?.1.split_once("\n```").map(|(json, _)| json)
}

/// A demo library's results (`dina run --demos`): the target with the winner's result, every
/// demo's result in its own entity beside the same target, the ranking and the scores (mm) as
/// bars in rank order. All timeless: a library run has no iterations to scrub.
pub fn library_messages(library: &crate::pipeline::library::Library, target: &crate::mesh::Mesh) -> Message {
    use super::scene::{mesh_message, ANCHOR_COLOR, SOURCE_COLOR};
    const TARGET_COLOR: [u8; 4] = [SOURCE_COLOR[0], SOURCE_COLOR[1], SOURCE_COLOR[2], 160];
    let mut batch = vec![
        Message::Clock(super::Clock::Static),
        mesh_message(paths::LIBRARY_WINNER_TARGET, target, SOURCE_COLOR),
        mesh_message(paths::LIBRARY_TARGET, target, TARGET_COLOR),
    ];
    let mut scores = Vec::new();
    for (rank, &k) in library.ranking.iter().enumerate() {
        let entry = &library.entries[k];
        let Ok((analogy, outcome)) = &entry.result else { continue };
        let mesh = analogy.final_mesh(outcome);
        let winner = rank == 0;
        let color = if winner { ANCHOR_COLOR } else { [ANCHOR_COLOR[0], ANCHOR_COLOR[1], ANCHOR_COLOR[2], 110] };
        batch.push(mesh_message(&paths::library_demo(rank + 1, &demo_name(&entry.path)), &mesh, color));
        if winner {
            batch.push(mesh_message(paths::LIBRARY_WINNER_ANCHOR, &mesh, ANCHOR_COLOR));
        }
        scores.push(entry.score.unwrap_or(f64::NAN) * 1000.0);
    }
    batch.push(Message::Bars { entity: paths::LIBRARY_SCORES.into(), values: scores });
    batch.push(document(paths::LIBRARY_RANKING, library_ranking_markdown(library)));
    Message::Batch(batch)
}

/// A demo's short name: its file's name without the extension.
pub fn demo_name(path: &std::path::Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string())
}

/// The ranking as a markdown table: rank, demo, score (mean ITF error, mm), the final result's
/// contact F1 and penetration against its own demo, or the demo's error.
pub fn library_ranking_markdown(library: &crate::pipeline::library::Library) -> String {
    let mut md = String::from(
        "# demo library: ranking\n\nScore: the final objective per ITF point (the mean ITF distance error, with L_PEN at the optimiser's weight), mm; lower is better. F1 and V are each result's against its own demo.\n\n| rank | demo | score (mm) | F1 | V (cm^3) |\n|---|---|---|---|---|\n",
    );
    for (rank, &k) in library.ranking.iter().enumerate() {
        let e = &library.entries[k];
        let name = demo_name(&e.path);
        let mark = if rank == 0 && e.score.is_some() { " (winner)" } else { "" };
        match &e.result {
            Ok((_, outcome)) => {
                let s = outcome.final_scores();
                let f1 = s.and_then(|s| s.f1).map_or("n/a".into(), |f| format!("{f:.3}"));
                let v = s.map_or("n/a".into(), |s| format!("{:.2}", s.penetration_cm3));
                let score = e.score.map_or("n/a".into(), |s| format!("{:.3}", s * 1000.0));
                md += &format!("| {} | {name}{mark} | {score} | {f1} | {v} |\n", rank + 1);
            }
            Err(error) => {
                md += &format!("| {} | {name} | failed: {} | | |\n", rank + 1, error.to_string().replace('|', "/"))
            }
        }
    }
    md
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_arrows_are_at_the_recorded_multiples_of_forces_every() {
        use super::forces_every;
        assert_eq!(forces_every(1, 10), 10);
        assert_eq!(forces_every(3, 10), 30);
        assert_eq!(forces_every(4, 10), 20);
        assert_eq!(forces_every(20, 10), 20);
        assert_eq!((forces_every(0, 10), forces_every(5, 0)), (0, 0));
        assert_eq!(forces_every(999_983, 1_000_000), 999_983_000_000);
        assert_eq!(forces_every(usize::MAX, usize::MAX - 1), 0);
    }
}
