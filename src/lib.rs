//! `dina`: Deformable INteraction Analogy (DINA) with a Rerun visual debugger.
//!
//! Data flows one way: each layer uses only the layers above it (`tests/layering.rs` checks it).
//! 1. Helpers: [`geometry`], [`text`] (reading text files), [`parallel`] (thread counts),
//!    [`cancel`] (the run's cancellation token), [`colormap`], [`cpu`] (which vector build runs).
//! 2. Surfaces: [`mesh`] (load, check, write), [`builtin`] (the embedded demo's objects),
//!    [`distance`] (d(p, O)), [`sampling`] (surface samples, the run's random streams).
//! 3. What the paper builds on surfaces: [`hand`] (hand models), [`interface`] (the IBS and the
//!    ITF, section 3.1), [`metrics`] (the measures of section 4.1).
//! 4. Inputs: [`settings`] (the method's settings), [`demo`] (demo files), [`grasp`] (authoring
//!    hand demos), [`capture`] (captured sequences written as demo files).
//! 5. The method: [`objective`] (L_ITF and L_PEN, Eqs. 2-4), [`analogy`] (a demo and a target,
//!    prepared), [`optimise`] (RINA and DINA, section 3.2), [`evaluate`] (a result scored against
//!    its demo).
//! 6. Runs: [`pipeline`] (one analogy, written once, and its run loop), [`eval`] (the paper's
//!    evaluation over a manifest of pairs and variants: jobs, resume, shards, tables), then
//!    `recorder` (the only code that talks to Rerun, in its own thread; the `viewer` feature),
//!    [`export`] (JSON), [`plots`] (SVG) and [`outputs`] (where a command writes, checked
//!    against its inputs before any work).
//!
//! Names follow the paper: IBS, ITF, RINA, DINA, L_ITF, L_PEN, O_a (anchor), O_s (source), O_t
//! (target).
//!
//! Without the default `viewer` feature the library builds without the `rerun` crate.

pub mod analogy;
pub mod builtin;
pub mod cancel;
pub mod capture;
pub mod colormap;
pub mod cpu;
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
pub mod outputs;
pub mod parallel;
pub mod pipeline;
pub mod plots;
#[cfg(feature = "viewer")]
pub mod recorder;
pub mod sampling;
pub mod settings;
pub mod text;
