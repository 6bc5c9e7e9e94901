//! `keypoints/1` files: 21 captured hand keypoints, the input of `dina fit`.
//!
//! ```json
//! {
//!   "format": "keypoints/1",
//!   "order": "mano",            // or "openpose" (see dina::hand::keypoints)
//!   "units": "metres",          // or "millimetres"
//!   "side": "right",            // optional
//!   "keypoints": [[x, y, z], ...],   // 21 points, world coordinates
//!   "object": {                 // optional: the object held, its mesh relative to this file
//!     "mesh": "mug.obj",
//!     "transform": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
//!   }
//! }
//! ```

use super::MeshSource;
use crate::geometry::{Matrix4, Point3};
use crate::hand::keypoints::KeypointOrder;
use crate::hand::Side;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A parsed `keypoints/1` file: the points in metres, rearranged into the `mano` order.
#[derive(Clone, Debug)]
pub struct Keypoints {
    pub order: KeypointOrder,
    pub side: Option<Side>,
    pub mano_order: [Point3<f64>; 21],
    /// The object's mesh (a path resolved against the file, or a built-in) and its transform.
    pub object: Option<(MeshSource, Matrix4<f64>)>,
    pub warnings: Vec<String>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    format: String,
    order: String,
    units: String,
    #[serde(default)]
    side: Option<String>,
    keypoints: Vec<Vec<f64>>,
    #[serde(default)]
    object: Option<RawObject>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    mesh: String,
    #[serde(default)]
    transform: Option<Vec<Vec<f64>>>,
}

/// Why a keypoints file could not be used. Wrapped errors' texts are part of the messages, so they are not also
/// their `source()`: the command line prints an error's sources after it.
#[derive(Debug, thiserror::Error)]
pub enum KeypointsError {
    #[error("{}: cannot read the keypoints file ({error}); check the path", .path.display())]
    Unreadable { path: PathBuf, error: std::io::Error },
    #[error("{}: {problem}", .path.display())]
    Invalid { path: PathBuf, problem: KeypointsProblem },
}

/// What is wrong in a keypoints file.
#[derive(Debug, thiserror::Error)]
pub enum KeypointsProblem {
    #[error("the keypoints hold NaN or Infinity; each keypoint is 3 finite numbers (a joint the capture lost must be filled in)")]
    NotFinite,
    #[error("not a keypoints/1 file: {0} (the format is in docs/hands.md)")]
    NotKeypoints(serde_json::Error),
    #[error("format is '{0}'; dina reads 'keypoints/1'")]
    Format(String),
    #[error("order '{0}': use \"mano\" or \"openpose\"")]
    Order(String),
    #[error("units '{0}': use \"metres\" or \"millimetres\"")]
    Units(String),
    #[error("{0} keypoints; a hand has 21 (the wrist, 3 joints and a tip per digit)")]
    Count(usize),
    /// `name` is the keypoint's in the file's order.
    #[error("keypoint {index} ({name}) is {point:?}; each keypoint is 3 finite numbers")]
    Point { index: usize, name: String, point: Vec<f64> },
    #[error("every keypoint is at the same place")]
    AllAtOnePlace,
    /// The span, metres.
    #[error("the keypoints span {0:e} m from the wrist: no hand does (a hand spans about 0.2 m, 200 in millimetres); check the coordinates and \"units\"")]
    Span(f64),
    #[error("the keypoints lie {magnitude:e} m from the origin and span only {span:e} m: at that distance floating point cannot keep the hand's shape; give them near the object")]
    FarFromOrigin { magnitude: f64, span: f64 },
    #[error("side {0}")]
    Side(crate::hand::UnknownSide),
    #[error("object.transform: 4 rows of 4 numbers (row-major)")]
    ObjectShape,
    #[error("object.transform: {0}")]
    ObjectTransform(crate::geometry::transform::TransformError),
    #[error("object.mesh: {0}")]
    ObjectMesh(super::UnknownBuiltin),
}

/// A hand span above this (metres, wrist to the furthest keypoint) is not a hand in metres.
const LARGEST_HAND: f64 = 0.5;
/// One below this is not a hand in millimetres.
const SMALLEST_HAND_MM: f64 = 20.0;
/// Spans (metres, as the file's units give them) beyond these are no hand's in any units a
/// capture is written in: even micrometres read as metres, or metres read as millimetres, fall
/// inside. Fitting a hand to them only gives NaN.
const SPAN_LIMITS: (f64, f64) = (1e-5, 1e3);

impl Keypoints {
    pub fn load(path: &Path) -> Result<Self, KeypointsError> {
        let text =
            crate::text::read_text(path).map_err(|error| KeypointsError::Unreadable { path: path.into(), error })?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, KeypointsError> {
        let fail = |problem| KeypointsError::Invalid { path: path.into(), problem };
        let raw: Raw = serde_json::from_str(crate::text::strip_bom(text)).map_err(|e| {
            // Python's json writes NaN and Infinity, which JSON (and so serde) does not know.
            if ["NaN", "Infinity"].iter().any(|w| text.contains(w)) {
                fail(KeypointsProblem::NotFinite)
            } else {
                fail(KeypointsProblem::NotKeypoints(e))
            }
        })?;
        if raw.format != "keypoints/1" {
            return Err(fail(KeypointsProblem::Format(raw.format)));
        }
        let order = KeypointOrder::parse(&raw.order).ok_or_else(|| fail(KeypointsProblem::Order(raw.order.clone())))?;
        let scale = match raw.units.as_str() {
            "metres" | "meters" | "m" => 1.0,
            "millimetres" | "millimeters" | "mm" => 1e-3,
            other => return Err(fail(KeypointsProblem::Units(other.into()))),
        };
        if raw.keypoints.len() != 21 {
            return Err(fail(KeypointsProblem::Count(raw.keypoints.len())));
        }
        let mut points = [Point3::origin(); 21];
        for (i, p) in raw.keypoints.iter().enumerate() {
            if p.len() != 3 || p.iter().any(|x| !x.is_finite()) {
                let name = order.names()[i].clone();
                return Err(fail(KeypointsProblem::Point { index: i, name, point: p.clone() }));
            }
            points[i] = Point3::new(p[0], p[1], p[2]) * scale;
        }
        let mano_order = crate::hand::keypoints::to_mano_order(&points, order);
        let span = mano_order.iter().map(|p| (p - mano_order[0]).norm()).fold(0.0, f64::max);
        let mut warnings = Vec::new();
        if scale == 1.0 && span > LARGEST_HAND {
            warnings.push(format!(
                "the hand spans {span:.1} units from the wrist: these look like millimetres, not metres; set \"units\": \"millimetres\""
            ));
        }
        if scale == 1e-3 && span * 1e3 < SMALLEST_HAND_MM {
            warnings.push(format!(
                "the hand spans {:.3} mm from the wrist: these look like metres, not millimetres; set \"units\": \"metres\"",
                span * 1e3
            ));
        }
        if span == 0.0 {
            return Err(fail(KeypointsProblem::AllAtOnePlace));
        }
        if !(SPAN_LIMITS.0..=SPAN_LIMITS.1).contains(&span) {
            return Err(fail(KeypointsProblem::Span(span)));
        }
        // As for meshes: far from the origin against its size, f64 no longer keeps the shape.
        let magnitude = mano_order.iter().map(|p| p.coords.abs().max()).fold(0.0, f64::max);
        if span < 1e-9 * magnitude {
            return Err(fail(KeypointsProblem::FarFromOrigin { magnitude, span }));
        }
        let side =
            raw.side.as_deref().map(str::parse::<Side>).transpose().map_err(|e| fail(KeypointsProblem::Side(e)))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let object = match raw.object {
            None => None,
            Some(o) => {
                let m = match o.transform {
                    None => Matrix4::identity(),
                    Some(rows) => {
                        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
                        if rows.len() != 4 || rows.iter().any(|r| r.len() != 4) {
                            return Err(fail(KeypointsProblem::ObjectShape));
                        }
                        let m = Matrix4::from_row_slice(&flat);
                        crate::geometry::transform::validate_affine(&m)
                            .map_err(|e| fail(KeypointsProblem::ObjectTransform(e)))?;
                        m
                    }
                };
                let mesh = MeshSource::parse(&o.mesh, base).map_err(|e| fail(KeypointsProblem::ObjectMesh(e)))?;
                Some((mesh, m))
            }
        };
        Ok(Self { order, side, mano_order, object, warnings })
    }
}

/// A `keypoints/1` document of `mano_order` points (metres) in `order`.
pub fn keypoints_json(mano_order: &[Point3<f64>; 21], order: KeypointOrder, side: Side) -> serde_json::Value {
    let points = crate::hand::keypoints::in_order(mano_order, order);
    serde_json::json!({
        "format": "keypoints/1",
        "order": order.name(),
        "units": "metres",
        "side": side.to_string(),
        "keypoints": points.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(order: &str, units: &str, n: usize, scale: f64) -> String {
        let pts: Vec<[f64; 3]> = (0..n).map(|i| [i as f64 * 0.01 * scale, 0.002 * scale, 0.0]).collect();
        serde_json::json!({"format": "keypoints/1", "order": order, "units": units, "keypoints": pts}).to_string()
    }

    #[test]
    fn reads_both_orders_and_refuses_bad_input() {
        let p = Path::new("/k/grasp.json");
        let k = Keypoints::parse(&doc("openpose", "metres", 21, 1.0), p).unwrap();
        // OpenPose's thumb tip (index 4) is the mano order's 16.
        assert!((k.mano_order[16].x - 0.04).abs() < 1e-12);
        assert!(k.warnings.is_empty());
        let e = Keypoints::parse(&doc("mano", "metres", 20, 1.0), p).unwrap_err().to_string();
        assert!(e.contains("/k/grasp.json") && e.contains("20 keypoints"), "{e}");
        let e = Keypoints::parse(&doc("coco", "metres", 21, 1.0), p).unwrap_err().to_string();
        assert!(e.contains("order 'coco'"), "{e}");
        let e = Keypoints::parse(&doc("mano", "metres", 21, 1.0).replace("0.002", "NaN"), p).unwrap_err().to_string();
        assert!(e.contains("NaN") && e.contains("finite"), "{e}");
        let text = doc("mano", "metres", 21, 1.0).replacen("0.002", "null", 1);
        assert!(Keypoints::parse(&text, p).is_err());
        // Millimetres given as metres: warned.
        let k = Keypoints::parse(&doc("mano", "metres", 21, 1000.0), p).unwrap();
        assert!(k.warnings[0].contains("millimetres"), "{:?}", k.warnings);
        let k = Keypoints::parse(&doc("mano", "millimetres", 21, 1000.0), p).unwrap();
        assert!(k.warnings.is_empty() && (k.mano_order[1].x - 0.01).abs() < 1e-12);
        // No hand spans 1e300 m (its fit would be NaN) or a nanometre.
        for scale in [1e300, 1e8, 1e-7] {
            let e = Keypoints::parse(&doc("mano", "metres", 21, scale), p).unwrap_err().to_string();
            assert!(e.contains("/k/grasp.json") && e.contains("no hand does") && e.contains("units"), "{e}");
        }
        let pts: Vec<[f64; 3]> = (0..21).map(|i| [1e12 + i as f64 * 0.01, 0.002 * (i % 3) as f64, 0.0]).collect();
        let far = serde_json::json!({"format": "keypoints/1", "order": "mano", "units": "m", "keypoints": pts});
        let e = Keypoints::parse(&far.to_string(), p).unwrap_err().to_string();
        assert!(e.contains("floating point"), "{e}");
        // A byte-order mark at the start is not an error.
        let k = Keypoints::parse(&format!("\u{feff}{}", doc("mano", "metres", 21, 1.0)), p).unwrap();
        assert!((k.mano_order[1].x - 0.01).abs() < 1e-12);
    }
}
