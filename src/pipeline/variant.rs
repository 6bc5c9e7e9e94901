//! The variants of the pipeline that the paper's Table 2 compares: which anchor points carry the
//! distance features, which loss terms are on, and whether DINA follows RINA.

/// One setting of the pipeline, as the paper's Table 2 compares them.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub name: &'static str,
    pub points: crate::analogy::PointSelection,
    pub itf: bool,
    pub pen: bool,
    /// What follows RINA on a hand anchor (rigid anchors stop after RINA whatever this says).
    pub step: Step,
    /// `Paper` runs the method as the paper did ([`crate::demo::preset`]); `Ours` keeps the
    /// demo's settings.
    pub preset: crate::demo::preset::Preset,
    pub about: &'static str,
    /// Settings applied on top of the demo's (`NAME@dina.starts=3,...`).
    pub overrides: Vec<crate::demo::overrides::Override>,
}

/// The deformable step of a variant, after RINA.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// None: RINA's rigid result is the result.
    Rigid,
    /// DINA from RINA's result (the paper's method).
    Dina,
    /// `one_step@W`: instead of DINA after RINA, the pose and the articulation optimised
    /// together from RINA's initial poses, with an L1 pull of weight W on the joint angles'
    /// departure from the demo (the paper's Figure 4 baseline).
    OneStep(f64),
    /// `c_rina_c` and `contactopt_rough`: instead of DINA, ContactOpt's optimisation (the
    /// paper's section 4.2; [`crate::optimise::contactopt`]) from this start.
    ContactOpt(ContactStart),
}

/// Where ContactOpt's optimisation starts; the object's target contact map is RINA's either way
/// (ContactOpt's own comes from its DeepContact network).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactStart {
    /// RINA's result: the paper's C_RINA_C.
    Rina,
    /// The demo's hand placed at the target by the centroid alignment RINA's restarts start
    /// from, unturned: ContactOpt's rough initialisation.
    Rough,
}

/// `dina`'s settings under another name: the ITF, both terms, DINA after RINA, our preset.
const fn ours(name: &'static str, about: &'static str) -> Variant {
    Variant {
        name,
        points: crate::analogy::PointSelection::Itf,
        itf: true,
        pen: true,
        step: Step::Dina,
        preset: crate::demo::preset::Preset::Ours,
        about,
        overrides: Vec::new(),
    }
}

/// Builders of the table's entries from [`ours`] (by value: a constant cannot drop a `Vec`).
impl Variant {
    const fn preset(mut self, preset: crate::demo::preset::Preset) -> Self {
        self.preset = preset;
        self
    }
    const fn step(mut self, step: Step) -> Self {
        self.step = step;
        self
    }
    const fn terms(mut self, itf: bool, pen: bool) -> Self {
        (self.itf, self.pen) = (itf, pen);
        self
    }
    const fn points(mut self, points: crate::analogy::PointSelection) -> Self {
        self.points = points;
        self
    }
}

pub const VARIANTS: [Variant; 11] = {
    use crate::analogy::PointSelection::*;
    [
        ours("dina", "ours: ITF, L_ITF + L_PEN, RINA then DINA"),
        ours("paper", "the paper's method: every ITF point, 10 independent restarts, no screening, pruning or merging, then DINA")
            .preset(crate::demo::preset::Preset::Paper),
        ours("rina", "RINA alone").step(Step::Rigid),
        ours("only_itf", "only L_ITF").terms(true, false),
        ours("only_pen", "only L_PEN").terms(false, true),
        ours("anchor", "all anchor samples instead of the ITF").points(Anchor),
        ours("contact", "anchor samples within 2 mm of the source").points(Contact),
        ours(
            "one_step",
            "one_step@W: pose and articulation together from RINA's initial poses, an L1 pull of weight W to the demo's joint angles (the paper's Figure 4)",
        )
        // The weight is given after @ (`variant` requires it).
        .step(Step::OneStep(0.0)),
        ours(
            "c_rina_c",
            "C_RINA_C: ContactOpt's optimisation from RINA's result, the hand's target contact from the demo, the object's from RINA's result (the paper's Table 1)",
        )
        .step(Step::ContactOpt(ContactStart::Rina)),
        ours(
            "contactopt_rough",
            "ContactOpt's optimisation from a rough initialisation (the demo's hand at the target's centroid), the object's target contact from RINA's result",
        )
        .step(Step::ContactOpt(ContactStart::Rough)),
        ours("bps", "a basis point set around the anchor (rigid: off-surface points cannot follow the hand's joints)")
            .points(Bps)
            .step(Step::Rigid),
    ]
};

/// Why a variant spec was refused, or its settings could not be applied to a demo.
/// Wrapped errors' texts are part of the messages, so they are not also
/// their `source()`: the command line prints an error's sources after it.
#[derive(Debug, thiserror::Error)]
pub enum VariantError {
    #[error("variant '{name}' unknown; the variants are {}, optionally with settings after @ (dina@dina.starts=3)", .known.join(", "))]
    Unknown { name: String, known: Vec<&'static str> },
    #[error("variant '{spec}': one_step needs the L1 weight after @, a number >= 0 (one_step@0.1)")]
    NoWeight { spec: String },
    #[error("variant '{spec}': {error}")]
    Weight { spec: String, error: crate::demo::limits::LimitError },
    #[error("variant '{spec}': {error}")]
    Settings { spec: String, error: Box<crate::demo::overrides::OverrideError> },
    #[error("variant '{spec}': {error}")]
    Clash { spec: String, error: crate::demo::preset::PresetClash },
    /// [`Variant::apply`]: a setting of the variant that the demo's preset decides.
    #[error(transparent)]
    DemoPreset(crate::demo::preset::PresetClash),
    /// [`Variant::apply`]: a setting of the variant outside its range on this demo.
    #[error(transparent)]
    Setting(Box<crate::demo::overrides::OverrideError>),
}

/// The variant named `spec`: a name of [`VARIANTS`], optionally with demo settings after `@`
/// (`dina@dina.starts=3,objective.max_itf_points=2000`, see [`crate::demo::overrides`]).
pub fn variant(spec: &str) -> Result<Variant, VariantError> {
    let (name, settings) = spec.split_once('@').unwrap_or((spec, ""));
    let mut v = VARIANTS
        .iter()
        .find(|v| v.name == name)
        .cloned()
        .ok_or_else(|| VariantError::Unknown { name: name.into(), known: VARIANTS.iter().map(|v| v.name).collect() })?;
    if v.name == "one_step" {
        // one_step@W, then settings as for any variant: one_step@0.1,dina.iterations=300.
        let (weight, rest) = settings.split_once(',').unwrap_or((settings, ""));
        let w: f64 = weight.trim().parse().map_err(|_| VariantError::NoWeight { spec: spec.into() })?;
        crate::demo::limits::check_l1_weight(w).map_err(|error| VariantError::Weight { spec: spec.into(), error })?;
        v.step = Step::OneStep(w);
        v.overrides = crate::demo::overrides::parse_list(rest)
            .map_err(|error| VariantError::Settings { spec: spec.into(), error: Box::new(error) })?;
    } else {
        v.overrides = crate::demo::overrides::parse_list(settings)
            .map_err(|error| VariantError::Settings { spec: spec.into(), error: Box::new(error) })?;
    }
    // The same rule as a demo file's: a setting the paper preset decides, beside it, is refused.
    let beside = format!("the variant {}", v.name);
    crate::demo::preset::check_clash(v.preset, |key| v.sets(key), &beside)
        .map_err(|error| VariantError::Clash { spec: spec.into(), error })?;
    Ok(v)
}

impl Default for Variant {
    /// Ours, the paper's method: `dina`.
    fn default() -> Self {
        VARIANTS[0].clone()
    }
}

impl Variant {
    /// The variant's spec without its settings (`one_step@W` keeps its weight): what a
    /// recording's replay plan names, its demo holding the settings already.
    pub fn base_spec(&self) -> String {
        match self.step {
            Step::OneStep(w) => format!("{}@{w}", self.name),
            _ => self.name.to_string(),
        }
    }

    /// What the result after RINA is called in reports and recordings: `DINA`, or the step
    /// that takes its place.
    pub fn articulated_name(&self) -> &'static str {
        match self.step {
            Step::Rigid | Step::Dina => "DINA",
            Step::OneStep(_) => "one step",
            Step::ContactOpt(ContactStart::Rina) => "C_RINA_C",
            Step::ContactOpt(ContactStart::Rough) => "ContactOpt (rough start)",
        }
    }

    /// Where that step starts, as a recording's log says it; `starts` is `dina.starts`.
    pub fn articulated_start(&self, starts: usize) -> String {
        match self.step {
            Step::Rigid | Step::Dina if starts > 1 => format!("each of up to {starts} of RINA's best distinct results"),
            Step::Rigid | Step::Dina => "RINA's best pose".into(),
            Step::OneStep(_) => "each of RINA's initial poses".into(),
            Step::ContactOpt(ContactStart::Rina) => "RINA's result".into(),
            Step::ContactOpt(ContactStart::Rough) => "the demo's hand at the target's centroid".into(),
        }
    }

    /// Whether the variant's settings set `key` (`section.field`).
    pub fn sets(&self, key: &str) -> bool {
        self.overrides.iter().any(|o| format!("{}.{}", o.section, o.field) == key)
    }

    /// The demo as this variant runs it: its preset, then its settings, each checked as a demo
    /// file's would be. A demo under the paper preset (its `[method]`, or `--preset paper`) may
    /// not have a setting the preset decides changed by the variant either.
    pub fn apply(&self, demo: &mut crate::demo::Demo) -> Result<(), VariantError> {
        use crate::demo::preset::{self, Preset};
        if demo.preset == Preset::Paper && self.preset != Preset::Paper {
            preset::check_clash(Preset::Paper, |key| self.sets(key), "the demo's preset")
                .map_err(VariantError::DemoPreset)?;
        }
        if self.preset == Preset::Paper {
            preset::apply(Preset::Paper, demo);
        }
        self.overrides.iter().try_for_each(|o| o.apply(demo)).map_err(|e| VariantError::Setting(Box::new(e)))
    }

    /// DINA follows RINA: a deforming variant on a hand anchor (BPS points cannot follow the
    /// hand's joints, so BPS stays rigid).
    pub fn deforms(&self) -> bool {
        self.step != Step::Rigid && self.points != crate::analogy::PointSelection::Bps
    }
}

#[cfg(test)]
mod tests {
    use super::variant;

    #[test]
    fn specs_that_contradict_themselves_or_their_preset_are_refused() {
        let e = variant("dina@rina.restarts=2,rina.restarts=3").unwrap_err().to_string();
        assert!(e.contains("rina.restarts") && e.contains("twice"), "{e}");
        let e = variant("paper@rina.screen=5").unwrap_err().to_string();
        assert!(e.contains("rina.screen") && e.contains("paper preset"), "{e}");
        // Settings the preset leaves alone are fine beside it.
        assert_eq!(variant("paper@dina.starts=2").unwrap().overrides.len(), 1);
        // A demo under the paper preset refuses them through any variant; others apply them.
        let mut demo = crate::demo::Demo::parse(crate::demo::BUILTIN_DEMO, "builtin:demo".as_ref()).unwrap();
        let screen = variant("dina@rina.screen=5").unwrap();
        screen.apply(&mut demo.clone()).unwrap();
        crate::demo::preset::apply(crate::demo::preset::Preset::Paper, &mut demo);
        let e = screen.apply(&mut demo).unwrap_err().to_string();
        assert!(e.contains("rina.screen") && e.contains("preset"), "{e}");
        let mut d = demo.clone();
        variant("dina@rina.restarts=2").unwrap().apply(&mut d).unwrap_err();
        variant("dina@dina.starts=2").unwrap().apply(&mut d).unwrap();
        assert_eq!(d.dina.starts, 2);
    }

    #[test]
    fn a_base_spec_names_the_same_variant_without_its_settings() {
        for spec in ["dina", "rina@rina.restarts=2", "paper", "one_step@0.125,dina.iterations=300", "c_rina_c"] {
            let v = variant(spec).unwrap();
            let base = variant(&v.base_spec()).unwrap();
            assert_eq!(
                (base.name, base.step, base.points, base.itf, base.pen, base.preset),
                (v.name, v.step, v.points, v.itf, v.pen, v.preset),
                "{spec}"
            );
            assert!(base.overrides.is_empty(), "{spec}");
        }
    }

    #[test]
    fn variants_parse_with_their_settings() {
        assert_eq!(variant("dina").unwrap().overrides.len(), 0);
        assert_eq!(variant("dina@dina.starts=3").unwrap().overrides.len(), 1);
        let v = variant("one_step@0.1").unwrap();
        assert_eq!((v.name, v.step, v.overrides.len()), ("one_step", super::Step::OneStep(0.1), 0));
        assert_eq!(variant("one_step@1,dina.iterations=300").unwrap().overrides.len(), 1);
        for bad in
            ["one_step", "one_step@-1", "one_step@x", "one_step@1e300", "one_step@inf", "nope", "dina@dina.nope=1"]
        {
            assert!(variant(bad).is_err(), "{bad}");
        }
        assert!(variant("one_step").unwrap_err().to_string().contains("one_step@0.1"));
        use super::ContactStart::*;
        use super::Step::{ContactOpt, Dina, Rigid};
        assert_eq!(variant("c_rina_c").unwrap().step, ContactOpt(Rina));
        assert_eq!(variant("contactopt_rough").unwrap().step, ContactOpt(Rough));
        assert_eq!(variant("dina").unwrap().step, Dina);
        // The table's entries differ from `dina` in what their names say, and in nothing else.
        use crate::analogy::PointSelection;
        let d = variant("dina").unwrap();
        let differs = |name: &str| {
            let v = variant(name).unwrap();
            [
                v.points != d.points,
                v.itf != d.itf,
                v.pen != d.pen,
                (v.step == Rigid) != (d.step == Rigid),
                v.preset != d.preset,
                matches!(v.step, ContactOpt(_)) != matches!(d.step, ContactOpt(_)),
            ]
        };
        assert_eq!(differs("rina"), [false, false, false, true, false, false]);
        assert_eq!(differs("only_itf"), [false, false, true, false, false, false]);
        assert_eq!(differs("only_pen"), [false, true, false, false, false, false]);
        assert_eq!(differs("paper"), [false, false, false, false, true, false]);
        assert_eq!(differs("c_rina_c"), [false, false, false, false, false, true]);
        assert_eq!(differs("one_step@0"), [false; 6]);
        let bps = variant("bps").unwrap();
        assert!(bps.points == PointSelection::Bps && bps.step == Rigid && !bps.deforms());
        assert_eq!(variant("anchor").unwrap().points, PointSelection::Anchor);
        assert_eq!(variant("contact").unwrap().points, PointSelection::Contact);
    }
}
