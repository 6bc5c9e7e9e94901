//! The views that answer "why" about a run: which points pulled the anchor where it went
//! ([`forces`]), whether a finger was held by a limit ([`joints`]), how the restarts ended
//! beside each other ([`restarts`]), whether a result is a minimum ([`landscape`]), and what the
//! colours and arrows mean ([`legend`]). Each turns computed data into recorder messages.

pub mod forces;
pub mod joints;
pub mod landscape;
pub mod legend;
pub mod restarts;

/// Positions as the recorder takes them.
pub(crate) fn f32s(points: &[crate::geometry::Point3<f64>]) -> Vec<[f32; 3]> {
    points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect()
}
