//! 4x4 world transforms given by users: parsing and validation.
//!
//! Users write matrices row-major (the way they are printed), as 16 numbers or 4 rows of 4.
//! Any invertible affine map is accepted (scaling a target is a legitimate experiment); the last
//! row must be `0 0 0 1`.

use nalgebra::{Matrix4, Point3};

/// Why a user's 4x4 transform was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TransformError {
    #[error("a JSON object is not a transform: a 4x4 transform is 16 numbers, flat or as 4 rows")]
    JsonObject,
    /// `entry` counts from 1, as users count.
    #[error("'{text}' (entry {entry}) is not a number: a 4x4 transform is 16 numbers")]
    NotANumber { text: String, entry: usize },
    #[error("a 4x4 transform needs 16 numbers (row-major), found {0}")]
    Count(usize),
    #[error("the 4x4 transform has a non-finite entry")]
    NonFinite,
    /// `entry` counts from 1, row-major.
    #[error("entry {entry} of the 4x4 transform is {value:e}: its entries must be within ±{MAX_ENTRY:e} (a million metres of translation, or a millionfold scale)")]
    TooLarge { entry: usize, value: f64 },
    #[error("the last row of the 4x4 transform must be 0 0 0 1 (an affine map), found {x} {y} {z} {w}")]
    LastRow { x: f64, y: f64, z: f64, w: f64 },
    #[error("the 4x4 transform is not invertible (determinant of its 3x3 part is {det:e})")]
    Singular { det: f64 },
}

/// Parses 16 numbers, row-major, separated by commas, whitespace or brackets (so a JSON
/// `[[..],[..],[..],[..]]` or a flat list both work).
pub fn parse_matrix4(text: &str) -> Result<Matrix4<f64>, TransformError> {
    let numbers: Vec<&str> = text
        .split(|c: char| c.is_whitespace() || matches!(c, ',' | '[' | ']' | ';'))
        .filter(|s| !s.is_empty())
        .collect();
    if text.trim_start().starts_with('{') {
        return Err(TransformError::JsonObject);
    }
    // What is not a number is the news, before how many numbers there are.
    if let Some((k, s)) = numbers.iter().enumerate().find(|(_, s)| s.parse::<f64>().is_err()) {
        return Err(TransformError::NotANumber { text: s.to_string(), entry: k + 1 });
    }
    if numbers.len() != 16 {
        return Err(TransformError::Count(numbers.len()));
    }
    let mut values = [0.0; 16];
    for (k, s) in numbers.iter().enumerate() {
        values[k] = s.parse::<f64>().unwrap_or(f64::NAN);
    }
    let m = Matrix4::from_row_slice(&values);
    validate_affine(&m)?;
    Ok(m)
}

/// The largest entry a transform may have: beyond any placement or change of units, and small
/// enough that the placed meshes keep finite coordinates, squared distances and volumes.
pub const MAX_ENTRY: f64 = 1e6;

/// Checks that `m` is a finite, invertible affine transform with last row `0 0 0 1` and
/// entries within [`MAX_ENTRY`].
pub fn validate_affine(m: &Matrix4<f64>) -> Result<(), TransformError> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err(TransformError::NonFinite);
    }
    if let Some(k) = (0..16).find(|&k| m[(k / 4, k % 4)].abs() > MAX_ENTRY) {
        return Err(TransformError::TooLarge { entry: k + 1, value: m[(k / 4, k % 4)] });
    }
    let last = m.row(3);
    if last[0] != 0.0 || last[1] != 0.0 || last[2] != 0.0 || (last[3] - 1.0).abs() > 1e-12 {
        return Err(TransformError::LastRow { x: last[0], y: last[1], z: last[2], w: last[3] });
    }
    let det = m.fixed_view::<3, 3>(0, 0).determinant();
    if det.abs() < 1e-12 {
        return Err(TransformError::Singular { det });
    }
    Ok(())
}

/// Applies the affine map `m` to a point.
pub fn apply(m: &Matrix4<f64>, p: &Point3<f64>) -> Point3<f64> {
    m.transform_point(p)
}

/// Whether `m` mirrors space (negative determinant): triangles must then be flipped to keep
/// outward normals.
pub fn is_mirroring(m: &Matrix4<f64>) -> bool {
    m.fixed_view::<3, 3>(0, 0).determinant() < 0.0
}

/// A 4x4 matrix as 4 rows of 4 numbers (row-major), for serde's `with`: how every transform
/// is written in JSON and TOML.
pub mod rows {
    use nalgebra::Matrix4;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn of(m: &Matrix4<f64>) -> [[f64; 4]; 4] {
        [0, 1, 2, 3].map(|r| [0, 1, 2, 3].map(|c| m[(r, c)]))
    }

    pub fn matrix(rows: &[[f64; 4]; 4]) -> Matrix4<f64> {
        Matrix4::from_fn(|i, j| rows[i][j])
    }

    pub fn serialize<S: Serializer>(m: &Matrix4<f64>, s: S) -> Result<S::Ok, S::Error> {
        of(m).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Matrix4<f64>, D::Error> {
        <[[f64; 4]; 4]>::deserialize(d).map(|r| matrix(&r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_flat_and_nested() {
        let flat = parse_matrix4("1,0,0,0.1, 0,1,0,0, 0,0,1,0, 0,0,0,1").unwrap();
        let nested = parse_matrix4("[[1,0,0,0.1],[0,1,0,0],[0,0,1,0],[0,0,0,1]]").unwrap();
        assert_eq!(flat, nested);
        assert_eq!(flat[(0, 3)], 0.1, "row-major: translation in the last column");
    }

    #[test]
    fn rejects_bad_matrices() {
        assert!(parse_matrix4("1 0 0").unwrap_err().to_string().contains("16 numbers"));
        assert!(parse_matrix4("1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1").unwrap_err().to_string().contains("last row"));
        assert!(parse_matrix4("0 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1").unwrap_err().to_string().contains("not invertible"));
        // A translation or a scale beyond any placement would make the placed meshes NaN.
        assert_eq!(
            parse_matrix4("1 0 0 1e308 0 1 0 0 0 0 1 0 0 0 0 1"),
            Err(TransformError::TooLarge { entry: 4, value: 1e308 })
        );
        assert_eq!(
            parse_matrix4("1e300 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1"),
            Err(TransformError::TooLarge { entry: 1, value: 1e300 })
        );
        assert!(parse_matrix4("1000 0 0 1e6 0 1000 0 -1e6 0 0 1000 0 0 0 0 1").is_ok());
        assert!(parse_matrix4("x 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1").unwrap_err().to_string().contains("not a number"));
        assert!(parse_matrix4("nan 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1").unwrap_err().to_string().contains("non-finite"));
    }
}
