//! One analogy, start to end, written once (paper sections 3 and 4.1): load the demo and the
//! target, build the demo's interface (IBS and ITF, cached by content), prepare the target, RINA,
//! DINA for a hand, and score the results against the demo. The CLI, `dina eval`, `dina replay`,
//! the benchmarks and the tests all call [`Analogy`]; none of them repeats a step.
//!
//! ```no_run
//! # use dina::pipeline::{Analogy, Options};
//! # use dina::demo::{Demo, Object, MeshSource};
//! let demo = Demo::load("tests/demos/builtin_hand_on_can.toml".as_ref()).unwrap();
//! let target = Object { mesh: MeshSource::Builtin("slim_can".into()), transform: nalgebra::Matrix4::identity() };
//! let analogy = Analogy::prepare(&demo, &target, &Options::default(), &Default::default()).unwrap();
//! let outcome = analogy.run(&dina::optimise::Silent);
//! println!("{:?}", outcome.final_scores());
//! ```

pub mod library;
pub mod report;
pub mod run;
pub mod variant;

pub use variant::{variant, Step, Variant, VARIANTS};

use crate::analogy::{AnalogySetup, HandSetup};
use crate::demo::{Demo, LoadedAnchor, Object};
use crate::distance::SurfaceDistance;
use crate::evaluate::{interpenetration_cm3, interpenetration_warning, ScoreLevel, Scorer, Scores};
use crate::geometry::pose::RigidPose;
use crate::interface::cache::InterfaceCache;
use crate::interface::{IbsError, InterfaceSettings};
use crate::mesh::load::DEFAULT_WELD_TOLERANCE;
use crate::mesh::Mesh;
use crate::objective::articulated::HandPose;
use crate::optimise::dina::{distinct_starts, run_dina_starts, ArticulatedResult};
use crate::optimise::rina::{run_rina, RinaResult};
use crate::optimise::Observer;
use std::time::{Duration, Instant};

/// What a run does beyond what the demo file says (checked values; the CLI builds them from its
/// flags once).
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The variant of the method (the paper's Table 2); `dina` by default.
    pub variant: Variant,
    /// How much to score the results against the demo.
    pub score: ScoreLevel,
    /// Vertices of loaded meshes closer than this are merged.
    pub weld_tolerance: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self { variant: Variant::default(), score: ScoreLevel::All, weld_tolerance: DEFAULT_WELD_TOLERANCE }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("{0}")]
    Input(String),
    #[error("the demo's interface: {0}")]
    Interface(#[from] IbsError),
    /// The interface cache's stop was set while the target was prepared.
    #[error("stopped while the target was prepared (interrupted)")]
    Stopped,
}

/// Wall-clock time of each phase, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    pub load: f64,
    pub itf: f64,
    pub rina: f64,
    pub dina: f64,
    /// The scores of the results (partly while DINA runs).
    pub score: f64,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

/// A demo and a target, prepared for the analogy.
pub struct Analogy {
    /// The demo as run (overrides applied by the caller).
    pub demo: Demo,
    pub setup: AnalogySetup,
    /// The demo's hand (a hand anchor), with the ITF points attached to its skin.
    pub hand: Option<HandSetup>,
    pub options: Options,
    /// Loader warnings of the demo's objects and of the target, for the caller to show.
    pub warnings: Vec<String>,
    pub timings: Timings,
    /// Where the scores' reference of the demo is kept, beside its interface in the cache the
    /// analogy was prepared with (`None`: computed by every scorer).
    pub store: Option<crate::interface::cache::DerivedStore>,
}

/// RINA's result, DINA's (a deforming variant on a hand), and their scores.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub rina: RinaResult,
    pub dina: Option<ArticulatedResult>,
    pub rina_scores: Option<Scores>,
    pub dina_scores: Option<Scores>,
    pub timings: Timings,
    /// What the run found odd about its inputs (for the caller to show).
    pub warnings: Vec<String>,
}

impl Outcome {
    /// The scores of the final result (DINA's when it ran, else RINA's).
    pub fn final_scores(&self) -> Option<&Scores> {
        if self.dina.is_some() {
            self.dina_scores.as_ref()
        } else {
            self.rina_scores.as_ref()
        }
    }

    /// RINA's chosen rigid pose.
    pub fn rigid_pose(&self) -> &RigidPose {
        &self.rina.best().pose
    }
}

/// Loads an object of a demo (or the target) as a world-space mesh, with its warnings.
pub fn object_mesh(role: &str, object: &Object, weld: f64) -> Result<(Mesh, Vec<String>), PipelineError> {
    let (mesh, warnings) = object.mesh(weld).map_err(|e| PipelineError::Input(format!("{role}: {e}")))?;
    Ok((mesh, warnings.iter().map(|w| format!("{} ({role}): {w}", object.mesh.name())).collect()))
}

/// A demo's anchor and source loaded (world coordinates), with the loaders' warnings.
pub struct LoadedDemo {
    pub anchor: LoadedAnchor,
    pub source: Mesh,
    pub warnings: Vec<String>,
}

/// Loads a demo's anchor and source (world coordinates) as an analogy does, vertices within
/// `weld` merged ([`DEFAULT_WELD_TOLERANCE`] unless the user sets another).
pub fn load_demo(demo: &Demo, weld: f64) -> Result<LoadedDemo, PipelineError> {
    // Parsed side by side; the anchor's error first, as a sequential load would report it.
    let (anchor, source) = rayon::join(|| demo.anchor.load(weld), || object_mesh("source", &demo.source, weld));
    let anchor = anchor.map_err(|e| PipelineError::Input(format!("{}: anchor: {e}", demo.path.display())))?;
    let (source, mut warnings) = source.map_err(|e| PipelineError::Input(format!("{}: {e}", demo.path.display())))?;
    warnings.extend(anchor.warnings.iter().map(|w| format!("{}: {w}", demo.anchor.name())));
    Ok(LoadedDemo { anchor, source, warnings })
}

/// The IBS settings a demo's `[interface]` gives: the same sample count on both objects.
fn interface_settings(demo: &Demo) -> InterfaceSettings {
    InterfaceSettings {
        anchor_samples: demo.interface.samples,
        source_samples: demo.interface.samples,
        seed: demo.interface.seed,
    }
}

/// A demo's interface alone (section 3.1: its samples, IBS and ITF), its objects loaded as an
/// analogy loads them; from `cache` when it holds it.
pub fn demo_interface(
    demo: &Demo,
    weld: f64,
    cache: &InterfaceCache,
) -> Result<std::sync::Arc<crate::interface::Interaction>, PipelineError> {
    let loaded = load_demo(demo, weld)?;
    cache
        .get(&loaded.anchor.mesh, &loaded.source, &interface_settings(demo))
        .map_err(|e| PipelineError::Input(format!("{}: the demo's interface: {e}", demo.path.display())))
}

impl Analogy {
    /// Loads the demo's objects and the target, then prepares them ([`Self::from_loaded`]).
    pub fn prepare(
        demo: &Demo,
        target: &Object,
        options: &Options,
        cache: &InterfaceCache,
    ) -> Result<Self, PipelineError> {
        let t0 = Instant::now();
        // Parsed side by side; the demo's own errors first: they are the more useful news.
        let (loaded, target) = rayon::join(
            || load_demo(demo, options.weld_tolerance),
            || object_mesh("target", target, options.weld_tolerance),
        );
        let mut loaded = loaded?;
        let (target, target_warnings) = target?;
        loaded.warnings.extend(target_warnings);
        Self::loaded_with(demo, loaded, target, t0, options, cache)
    }

    /// Loads the demo's objects, then prepares them against a target mesh already loaded (world
    /// coordinates): a demo library shares one target among its demos.
    pub fn prepare_on(
        demo: &Demo,
        target: Mesh,
        options: &Options,
        cache: &InterfaceCache,
    ) -> Result<Self, PipelineError> {
        let t0 = Instant::now();
        let loaded = load_demo(demo, options.weld_tolerance)?;
        Self::loaded_with(demo, loaded, target, t0, options, cache)
    }

    fn loaded_with(
        demo: &Demo,
        LoadedDemo { anchor, source, warnings }: LoadedDemo,
        target: Mesh,
        t0: Instant,
        options: &Options,
        cache: &InterfaceCache,
    ) -> Result<Self, PipelineError> {
        let load = ms(t0.elapsed());
        let mut analogy = Self::from_loaded(demo, anchor, source, target, options, cache)?;
        analogy.warnings.extend(warnings);
        analogy.timings.load = load;
        Ok(analogy)
    }

    /// Prepares a demo whose objects are loaded (world coordinates) against a target mesh (world
    /// coordinates): the demo's interface (from `cache` when it holds it), the target's samples,
    /// the variant's points and terms, and the hand.
    pub fn from_loaded(
        demo: &Demo,
        anchor: LoadedAnchor,
        source: Mesh,
        target: Mesh,
        options: &Options,
        cache: &InterfaceCache,
    ) -> Result<Self, PipelineError> {
        let t0 = Instant::now();
        let mut demo = demo.clone();
        options.variant.apply(&mut demo).map_err(|e| PipelineError::Input(format!("{}: {e}", demo.path.display())))?;
        let (interaction, key) = cache.get_keyed(&anchor.mesh, &source, &interface_settings(&demo))?;
        if interaction.itf.is_empty() {
            return Err(PipelineError::Input(format!(
                "{}: the demo's ITF is empty: no anchor sample shares a Voronoi face with the source (are the objects far apart, or one inside the other?)",
                demo.path.display()
            )));
        }
        let v = &options.variant;
        let mut objective = demo.objective.clone();
        objective.weights.itf = if v.itf { demo.objective.weights.itf } else { 0.0 };
        objective.weights.pen = if v.pen { demo.objective.weights.pen } else { 0.0 };
        let mut setup =
            AnalogySetup::new(anchor.mesh, source, target, interaction, demo.interface.seed, &objective, &|| {
                cache.stopped()
            })
            .ok_or(PipelineError::Stopped)?;
        setup.select_points(v.points, demo.interface.seed);
        let hand = anchor.hand.map(|h| setup.hand(h));
        let mut warnings = Vec::new();
        if hand.is_some() && v.points == crate::analogy::PointSelection::Bps {
            warnings.push(format!(
                "variant {}: RINA alone on this hand demo (a basis point set's points off the hand cannot follow its joints): DINA does not run",
                v.name
            ));
        }
        Ok(Self {
            demo,
            setup,
            hand,
            options: options.clone(),
            warnings,
            timings: Timings { itf: ms(t0.elapsed()), ..Timings::default() },
            store: Some(cache.derived(key)),
        })
    }

    /// The most iterations the deformable step can take (0 when there is none): DINA's, or the
    /// one-step variant's RINA + DINA iterations.
    pub fn deformable_iterations(&self) -> usize {
        if !self.deforms() {
            return 0;
        }
        match self.options.variant.step {
            Step::Dina => self.demo.dina.iterations,
            Step::OneStep(_) => self.demo.rina.iterations + self.demo.dina.iterations,
            // ContactOpt's steps are not shown step by step.
            Step::ContactOpt(_) | Step::Rigid => 0,
        }
    }

    /// Whether DINA follows RINA: a hand anchor and a deforming variant.
    pub fn deforms(&self) -> bool {
        self.hand.is_some() && self.options.variant.deforms()
    }

    /// RINA (section 3.2): the anchor's rigid pose on the target, from the demo's restarts.
    pub fn rina(&self, seed: u64, observer: &dyn Observer) -> RinaResult {
        run_rina(&self.setup.objective(), &self.setup.frame, &self.demo.rina, seed, observer)
    }

    /// DINA (section 3.2): from a rigid pose and the demo's articulation, the hand's pose and
    /// articulation together. `None` for a rigid anchor. The result names no RINA restart
    /// (`from_restart` is 0); [`Self::dina_after`] starts from RINA's result itself.
    pub fn dina(&self, from: &RigidPose, observer: &dyn Observer) -> Option<ArticulatedResult> {
        self.dina_from(&[(0, *from)], observer)
    }

    /// DINA from RINA's result: from its `dina.starts` best distinct restarts (the paper: its
    /// best one), keeping the lowest final objective.
    pub fn dina_after(&self, rina: &RinaResult, observer: &dyn Observer) -> Option<ArticulatedResult> {
        let r = &self.demo.rina;
        let picked = distinct_starts(&rina.restarts, self.demo.dina.starts, r.merge_translation, r.merge_rotation_deg);
        let starts: Vec<(usize, RigidPose)> = picked.iter().map(|&k| (k, rina.restarts[k].pose)).collect();
        self.dina_from(&starts, observer)
    }

    /// DINA from each `(restart, rigid pose)` with the demo's articulation; the lowest final
    /// objective is kept.
    pub fn dina_from(&self, starts: &[(usize, RigidPose)], observer: &dyn Observer) -> Option<ArticulatedResult> {
        self.articulated_from(starts, &self.demo.dina, observer)
    }

    /// The one-step baseline of the paper's Figure 4 (`one_step@W`): the global pose and the
    /// articulation optimised together from each of RINA's initial poses (the same restarts),
    /// on L_ITF + L_PEN + W sum |theta - theta_demo|, the lowest objective kept. The paper gives
    /// no schedule for it; ours: RINA's iterations plus DINA's, RINA's rates for the pose (it
    /// starts as far as RINA does), DINA's for the joint angles, DINA's stop rule.
    pub fn one_step(&self, rina: &RinaResult, observer: &dyn Observer) -> Option<ArticulatedResult> {
        let (r, d) = (&self.demo.rina, &self.demo.dina);
        let settings = crate::optimise::dina::DinaSettings {
            iterations: r.iterations + d.iterations,
            lr_rotation: r.lr_rotation,
            lr_translation: r.lr_translation,
            ..d.clone()
        };
        let starts: Vec<(usize, RigidPose)> =
            rina.restarts.iter().filter(|s| !s.never_ran()).map(|s| (s.restart, s.initial)).collect();
        self.articulated_from(&starts, &settings, observer)
    }

    /// ContactOpt's optimisation with the demo's articulation, from RINA's best pose (C_RINA_C,
    /// the paper's Table 1) or from the rough centroid alignment (the variant's
    /// [`variant::ContactStart`]); the hand's target contact map from the demo (its hand against
    /// its source), the object's from RINA's result (RINA's hand against the target); both maps
    /// and the objects' points as ContactOpt makes them ([`crate::objective::contactopt`]).
    pub fn contactopt(&self, rina: &RinaResult, observer: &dyn Observer) -> Option<ArticulatedResult> {
        use crate::objective::contactopt::{contact_maps, map_settings, object_points, ContactObjective};
        use crate::optimise::contactopt::{run_contactopt, ContactOptSettings};
        let hand = self.hand.as_ref()?;
        let objective = self.setup.articulated_objective(hand, 0.0);
        let seed = self.demo.interface.seed;
        let (source, target) = (
            object_points(
                &self.setup.source,
                2048,
                &mut crate::sampling::rng(seed, crate::sampling::stream::CONTACTOPT_SOURCE),
            ),
            object_points(
                &self.setup.target,
                2048,
                &mut crate::sampling::rng(seed, crate::sampling::stream::CONTACTOPT_TARGET),
            ),
        );
        let at = |rigid: RigidPose| HandPose { rigid, articulation: hand.demo_articulation.clone() };
        let rina_pose = at(rina.best().pose);
        let demo_hand = objective.vertices(&at(RigidPose::identity_about(rina_pose.rigid.pivot)));
        let hand_target = contact_maps(&demo_hand, &source, &map_settings()).1;
        let object_target = contact_maps(&objective.vertices(&rina_pose), &target, &map_settings()).0;
        let frame = &self.setup.frame;
        let from = match self.options.variant.step {
            Step::ContactOpt(variant::ContactStart::Rough) => at(RigidPose {
                rotation: nalgebra::UnitQuaternion::identity(),
                translation: frame.target.coords,
                pivot: frame.source,
            }),
            _ => rina_pose,
        };
        let contact = ContactObjective::new(&objective, &target, &hand_target, &object_target, Default::default());
        let settings = ContactOptSettings::default();
        let c = run_contactopt(&contact, &from, &settings, seed, observer);
        // The result's terms are DINA's objective (L_ITF + L_PEN) at ContactOpt's start and end,
        // as for every articulated result; ContactOpt's own losses are kept beside them.
        let dina = self.dina_objective(hand);
        let mut hints = crate::objective::articulated::ArticulatedHints::new(&dina);
        let (start_terms, terms) = (dina.evaluate(&from, &mut hints).terms, dina.evaluate(&c.pose, &mut hints).terms);
        let mut result = ArticulatedResult {
            pose: c.pose,
            start_terms,
            terms,
            best_iteration: c.iterations.saturating_sub(1),
            iterations: c.iterations,
            from_restart: rina.best,
            starts: Vec::new(),
            contactopt: Some(c.losses),
        };
        result.starts = vec![crate::optimise::dina::DinaStart::of(rina.best, &result)];
        Some(result)
    }

    /// The articulated objective this analogy's deformable step minimises: L_ITF + L_PEN, the
    /// demo's optional L2 pull, and the one-step variant's L1 pull.
    pub fn dina_objective<'a>(
        &'a self,
        hand: &'a HandSetup,
    ) -> crate::objective::articulated::ArticulatedObjective<'a> {
        let mut objective = self.setup.articulated_objective(hand, self.demo.dina.regulariser);
        if let Step::OneStep(w) = self.options.variant.step {
            objective.regulariser_l1 = w;
        }
        objective
    }

    fn articulated_from(
        &self,
        starts: &[(usize, RigidPose)],
        settings: &crate::optimise::dina::DinaSettings,
        observer: &dyn Observer,
    ) -> Option<ArticulatedResult> {
        let hand = self.hand.as_ref()?;
        let objective = self.dina_objective(hand);
        let starts: Vec<(usize, HandPose)> = starts
            .iter()
            .map(|(k, rigid)| (*k, HandPose { rigid: *rigid, articulation: hand.demo_articulation.clone() }))
            .collect();
        Some(run_dina_starts(&objective, &starts, settings, observer))
    }

    /// The scorer of this analogy's results (the demo's reference computed once).
    pub fn scorer(&self, level: ScoreLevel) -> Option<Scorer<'_>> {
        (level != ScoreLevel::None).then(|| {
            let score = &self.demo.score;
            Scorer::new(
                &self.setup,
                self.demo.anchor.transform(),
                score.samples_of(self.setup.demo.anchor_samples.points.len()),
                score.seed(self.demo.interface.seed),
                score.redraw != 0,
                level == ScoreLevel::All,
                self.store.as_ref(),
            )
        })
    }

    /// The whole analogy: RINA, then DINA for a hand (a deforming variant), and the scores. The
    /// scorer's reference (the demo's contact and penetration, its IBS descriptor) is prepared
    /// beside RINA (whose last rounds often leave a core idle), RINA's result is scored beside
    /// DINA, DINA's after it.
    pub fn run(&self, observer: &dyn Observer) -> Outcome {
        let mut timings = self.timings;
        let level = self.options.score;
        let t0 = Instant::now();
        let ((rina, rina_ms), (scorer, interpenetration, reference_ms)) = rayon::join(
            || {
                let r = self.rina(self.demo.interface.seed, observer);
                (r, ms(t0.elapsed()))
            },
            || {
                let t = Instant::now();
                let s = self.scorer(level);
                // The demo's reference measures it when scoring; without scoring, it is
                // measured here, so that an interpenetrating demo is warned about either way.
                let v = match &s {
                    Some(s) => s.reference.penetration_cm3,
                    None => interpenetration_cm3(&self.setup.anchor_surface, &SurfaceDistance::new(&self.setup.source)),
                };
                (s, v, ms(t.elapsed()))
            },
        );
        timings.rina = rina_ms;
        let from = rina.best().pose;
        let ((dina, dina_ms), (rina_scores, score_ms)) = rayon::join(
            || {
                let t = Instant::now();
                let d = match self.options.variant.step {
                    _ if !self.deforms() || observer.should_stop() => None,
                    Step::ContactOpt(_) => self.contactopt(&rina, observer),
                    Step::OneStep(_) => self.one_step(&rina, observer),
                    Step::Dina | Step::Rigid => self.dina_after(&rina, observer),
                };
                (d, ms(t.elapsed()))
            },
            || {
                let t = Instant::now();
                let scores = scorer.as_ref().map(|s| s.rigid(&from));
                (scores, ms(t.elapsed()))
            },
        );
        timings.dina = dina_ms;
        observer.optimised(&rina, dina.as_ref());
        let t2 = Instant::now();
        let dina_scores = match (&scorer, &self.hand, &dina) {
            (Some(s), Some(h), Some(d)) => Some(s.deformed(h, &d.pose)),
            _ => None,
        };
        // Scoring's own time, whether or not it overlapped the optimisers.
        timings.score = reference_ms + score_ms + ms(t2.elapsed());
        let warnings =
            interpenetration_warning(&self.demo.path.display().to_string(), interpenetration).into_iter().collect();
        let mut outcome = Outcome { rina, dina, rina_scores, dina_scores, timings, warnings };
        if let Some(anchor) = scorer.as_ref().and_then(|_| self.final_mesh(&outcome).bounds()) {
            use crate::metrics::{penetration_voxel, MAX_PENETRATION_VOXELS, PENETRATION_VOXEL};
            let voxel = penetration_voxel(self.setup.target_surface.bounds(), &anchor, PENETRATION_VOXEL);
            if voxel != PENETRATION_VOXEL {
                outcome.warnings.push(format!(
                    "the penetration volume is counted in voxels of {:.0} mm, not the paper's 5 mm: the result and the target overlap over more than {MAX_PENETRATION_VOXELS} voxels of 5 mm (are the meshes in millimetres?)",
                    voxel * 1e3
                ));
            }
        }
        outcome
    }

    /// The anchor where RINA put it (world coordinates).
    pub fn rina_mesh(&self, pose: &RigidPose) -> Mesh {
        self.setup.anchor.transformed(&pose.matrix())
    }

    /// The hand where DINA put it, deformed (world coordinates).
    pub fn dina_mesh(&self, pose: &HandPose) -> Option<Mesh> {
        let hand = self.hand.as_ref()?;
        let vertices = self.setup.articulated_objective(hand, 0.0).vertices(pose);
        Some(Mesh::new(vertices, hand.model.rest.triangles.clone()))
    }

    /// The final anchor of an outcome (DINA's hand when it ran, else RINA's), world coordinates.
    pub fn final_mesh(&self, outcome: &Outcome) -> Mesh {
        match &outcome.dina {
            Some(d) => self.dina_mesh(&d.pose).unwrap_or_else(|| self.rina_mesh(outcome.rigid_pose())),
            None => self.rina_mesh(outcome.rigid_pose()),
        }
    }
}
