//! Scalar-to-colour maps for the viewer: a fixed range in, sRGB out. Pure functions.

/// Google's Turbo colormap (polynomial fit by its authors), `t` clamped to [0, 1]: dark blue
/// (low) through green and yellow to dark red (high).
pub fn turbo(t: f64) -> [u8; 3] {
    let x = if t.is_finite() { t.clamp(0.0, 1.0) } else { 1.0 };
    let r =
        0.13572138 + x * (4.61539260 + x * (-42.66032258 + x * (132.13108234 + x * (-152.94239396 + x * 59.28637943))));
    let g = 0.09140261 + x * (2.19418839 + x * (4.84296658 + x * (-14.18503333 + x * (4.27729857 + x * 2.82956604))));
    let b =
        0.10667330 + x * (12.64194608 + x * (-60.58204836 + x * (110.36276771 + x * (-89.90310912 + x * 27.34824973))));
    [r, g, b].map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// A colour scale over `[min, max]`: what a legend shows and how values are coloured.
#[derive(Clone, Debug, PartialEq)]
pub struct ColorScale {
    pub title: String,
    pub unit: String,
    pub min: f64,
    pub max: f64,
}

impl ColorScale {
    pub fn new(title: impl Into<String>, unit: impl Into<String>, min: f64, max: f64) -> Self {
        let max = if max > min { max } else { min + 1e-9 };
        Self { title: title.into(), unit: unit.into(), min, max }
    }

    /// A scale from 0 to the largest value (at least `floor`), for distances.
    pub fn for_values(title: &str, unit: &str, values: &[f64], floor: f64) -> Self {
        let max = values.iter().copied().filter(|v| v.is_finite()).fold(floor, f64::max);
        Self::new(title, unit, 0.0, max)
    }

    pub fn color(&self, value: f64) -> [u8; 3] {
        turbo((value - self.min) / (self.max - self.min))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turbo_ends_and_clamps() {
        let (lo, hi) = (turbo(0.0), turbo(1.0));
        let (blue, red) = (turbo(0.1), turbo(0.9));
        assert!(blue[2] > blue[0] && blue[2] > blue[1], "low values are blue: {blue:?}");
        assert!(red[0] > red[1] && red[0] > red[2], "high values are red: {red:?}");
        assert_eq!(turbo(-3.0), lo);
        assert_eq!(turbo(7.0), hi);
        assert_eq!(turbo(f64::NAN), hi);
        let s = ColorScale::new("d", "mm", 0.0, 10.0);
        assert_eq!(s.color(5.0), turbo(0.5));
    }
}
