//! `dina`: Deformable INteraction Analogy (DINA) with a Rerun visual debugger.
//!
//! Data flows one way, and the modules follow it:
//! [`mesh`] (load and check meshes) → [`sampling`] (surface samples) → [`interface`] (the IBS and
//! the ITF of the paper, section 3.1, using [`distance`] for d(p, O)) → [`recorder`] (the only
//! code that talks to Rerun, in its own thread) and [`export`] (JSON). [`geometry`] and
//! [`colormap`] are small pure helpers; [`builtin`] makes the objects of the embedded demo.
//! Names follow the paper: IBS, ITF, O_a (anchor), O_s (source), O_t (target).

pub mod analogy;
pub mod builtin;
pub mod colormap;
pub mod demo;
pub mod distance;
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
pub mod recorder;
pub mod sampling;
