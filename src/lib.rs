//! `dina`: Deformable INteraction Analogy (DINA) with a Rerun visual debugger.
//!
//! Data flows one way, and the modules follow it:
//! [`mesh`] (load, check, write meshes) and [`hand`] (hand models) → [`demo`] (demo files, and
//! [`capture`]: captured sequences written as demo files) →
//! [`sampling`] (surface samples) → [`interface`] (the IBS and the ITF of the paper, section
//! 3.1, using [`distance`] for d(p, O)) → [`analogy`] (a demo and a target, prepared) →
//! [`objective`] (L_ITF and L_PEN, Eqs. 2-4) → [`optimise`] (RINA and DINA, section 3.2) →
//! [`evaluate`] and [`metrics`] (section 4.1) → [`pipeline`] (all of it, written once) →
//! [`eval`] (the paper's evaluation over a manifest of pairs and variants: jobs, resume, shards,
//! tables) → `recorder` (the only code that talks to Rerun, in its own thread; the `viewer` feature) and
//! [`export`] (JSON). [`geometry`], [`colormap`] and [`text`] (reading text files) are small helpers; [`builtin`] makes
//! the objects of the embedded demo; [`grasp`] authors hand demos. Names follow the paper: IBS,
//! ITF, RINA, DINA, L_ITF, L_PEN, O_a (anchor), O_s (source), O_t (target).
//!
//! Without the default `viewer` feature the library builds without the `rerun` crate.

pub mod analogy;
pub mod builtin;
pub mod cancel;
pub mod capture;
pub mod colormap;
pub mod demo;
pub mod distance;
pub mod eval;
pub mod evaluate;
pub mod export;
pub mod geometry;
pub mod grasp;
pub mod hand;
pub mod interface;
pub mod mesh;
pub mod metrics;
pub mod objective;
pub mod optimise;
pub mod parallel;
pub mod pipeline;
pub mod plots;
#[cfg(feature = "viewer")]
pub mod recorder;
pub mod sampling;
pub mod text;
