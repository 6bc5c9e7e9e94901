//! The method's settings as a demo file holds them (its `[objective]`, `[rina]` and `[dina]`
//! sections), with their defaults. They live below the demo that reads them and the objective
//! and optimisers that use them, so that data flows one way.

pub mod dina;
pub mod objective;
pub mod rina;

pub use dina::DinaSettings;
pub use objective::{ObjectiveConfig, Weights};
pub use rina::{RinaSettings, RotationInit};
