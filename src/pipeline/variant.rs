//! The variants of the pipeline that the paper's Table 2 compares: which anchor points carry the
//! distance features, which loss terms are on, and whether DINA follows RINA.

/// One setting of the pipeline, as the paper's Table 2 compares them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variant {
    pub name: &'static str,
    pub points: crate::analogy::PointSelection,
    pub itf: bool,
    pub pen: bool,
    /// DINA after RINA (hand anchors; rigid anchors stop after RINA whatever this says).
    pub deform: bool,
    /// `Paper` runs the method as the paper did ([`crate::demo::preset`]); `Ours` keeps the
    /// demo's settings.
    pub preset: crate::demo::preset::Preset,
    pub about: &'static str,
}

pub const VARIANTS: [Variant; 8] = {
    use crate::analogy::PointSelection::*;
    use crate::demo::preset::Preset::{Ours, Paper};
    [
        Variant {
            name: "dina",
            points: Itf,
            itf: true,
            pen: true,
            deform: true, preset: Ours,
            about: "ours: ITF, L_ITF + L_PEN, RINA then DINA",
        },
        Variant {
            name: "paper",
            points: Itf,
            itf: true,
            pen: true,
            deform: true,
            preset: Paper,
            about: "the paper's method: every ITF point, 10 independent restarts, no screening, pruning or merging, then DINA",
        },
        Variant { name: "rina", points: Itf, itf: true, pen: true, deform: false, preset: Ours, about: "RINA alone" },
        Variant { name: "only_itf", points: Itf, itf: true, pen: false, deform: true, preset: Ours, about: "only L_ITF" },
        Variant { name: "only_pen", points: Itf, itf: false, pen: true, deform: true, preset: Ours, about: "only L_PEN" },
        Variant {
            name: "anchor",
            points: Anchor,
            itf: true,
            pen: true,
            deform: true, preset: Ours,
            about: "all anchor samples instead of the ITF",
        },
        Variant {
            name: "contact",
            points: Contact,
            itf: true,
            pen: true,
            deform: true, preset: Ours,
            about: "anchor samples within 2 mm of the source",
        },
        Variant {
            name: "bps",
            points: Bps,
            itf: true,
            pen: true,
            deform: false, preset: Ours,
            about: "a basis point set around the anchor (rigid: off-surface points cannot follow the hand's joints)",
        },
    ]
};

pub fn variant(name: &str) -> Option<Variant> {
    VARIANTS.iter().copied().find(|v| v.name == name)
}

impl Default for Variant {
    /// Ours, the paper's method: `dina`.
    fn default() -> Self {
        VARIANTS[0]
    }
}

impl Variant {
    /// DINA follows RINA: a deforming variant on a hand anchor (BPS points cannot follow the
    /// hand's joints, so BPS stays rigid).
    pub fn deforms(&self) -> bool {
        self.deform && self.points != crate::analogy::PointSelection::Bps
    }
}
