//! SVG plots of an evaluation (`dina eval`): the distribution of a measure per variant
//! (empirical cumulative distribution, one line per variant) and a measure against another
//! (one series of dots per variant). Written directly as SVG text, deterministic, with no font
//! or graphics stack (the viewer's fonts render the labels).

/// One series: its name and its values (for [`ecdf`]) or points (for [`scatter`]).
pub struct Series<T> {
    pub name: String,
    pub data: Vec<T>,
}

const W: f64 = 720.0;
const H: f64 = 440.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 180.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;

/// Distinct colours for up to 10 series (Tableau 10), then repeated.
const COLORS: [&str; 10] =
    ["#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"];

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A "nice" axis range and ticks covering [lo, hi].
fn ticks(lo: f64, hi: f64) -> (f64, f64, Vec<f64>) {
    let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - 0.5, lo + 0.5) };
    let raw = (hi - lo) / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let (a, b) = ((lo / step).floor() * step, (hi / step).ceil() * step);
    let n = ((b - a) / step).round() as usize;
    (a, b, (0..=n).map(|k| a + step * k as f64).collect())
}

struct Frame {
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        LEFT + (x - self.x.0) / (self.x.1 - self.x.0) * (W - LEFT - RIGHT)
    }
    fn py(&self, y: f64) -> f64 {
        H - BOTTOM - (y - self.y.0) / (self.y.1 - self.y.0) * (H - TOP - BOTTOM)
    }
}

/// The axes, ticks, labels and title; returns the frame and the SVG so far.
fn axes(title: &str, x_label: &str, y_label: &str, x: (f64, f64), y: (f64, f64)) -> (Frame, String) {
    let (x0, x1, xt) = ticks(x.0, x.1);
    let (y0, y1, yt) = ticks(y.0, y.1);
    let f = Frame { x: (x0, x1), y: (y0, y1) };
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"{W}\" height=\"{H}\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        (LEFT + W - RIGHT) / 2.0,
        escape(title)
    );
    for t in &xt {
        let p = f.px(*t);
        s += &format!(
            "<line x1=\"{p:.1}\" y1=\"{:.1}\" x2=\"{p:.1}\" y2=\"{:.1}\" stroke=\"#e5e5e5\"/>\n<text x=\"{p:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\n",
            f.py(y0),
            f.py(y1),
            H - BOTTOM + 18.0,
            fmt(*t)
        );
    }
    for t in &yt {
        let p = f.py(*t);
        s += &format!(
            "<line x1=\"{:.1}\" y1=\"{p:.1}\" x2=\"{:.1}\" y2=\"{p:.1}\" stroke=\"#e5e5e5\"/>\n<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>\n",
            f.px(x0),
            f.px(x1),
            LEFT - 6.0,
            p + 4.0,
            fmt(*t)
        );
    }
    s += &format!(
        "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#333\"/>\n\
         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n\
         <text x=\"18\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 18 {})\">{}</text>\n",
        W - LEFT - RIGHT,
        H - TOP - BOTTOM,
        (LEFT + W - RIGHT) / 2.0,
        H - 16.0,
        escape(x_label),
        (TOP + H - BOTTOM) / 2.0,
        (TOP + H - BOTTOM) / 2.0,
        escape(y_label)
    );
    (f, s)
}

fn fmt(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn legend(s: &mut String, k: usize, name: &str) {
    let y = TOP + 10.0 + 20.0 * k as f64;
    let x = W - RIGHT + 14.0;
    *s += &format!(
        "<g class=\"legend\"><rect x=\"{x}\" y=\"{:.1}\" width=\"14\" height=\"10\" fill=\"{}\"/><text x=\"{}\" y=\"{:.1}\">{}</text></g>\n",
        y - 9.0,
        COLORS[k % COLORS.len()],
        x + 20.0,
        y,
        escape(name)
    );
}

/// Empirical cumulative distributions: for each series, the fraction of its values <= x.
pub fn ecdf(title: &str, x_label: &str, series: &[Series<f64>]) -> String {
    let all: Vec<f64> = series.iter().flat_map(|s| s.data.iter().copied()).filter(|v| v.is_finite()).collect();
    let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if all.is_empty() { (0.0, 1.0) } else { (lo, hi) };
    let (f, mut s) = axes(title, x_label, "fraction of runs at or below", (lo, hi), (0.0, 1.0));
    for (k, series) in series.iter().enumerate() {
        let mut v: Vec<f64> = series.data.iter().copied().filter(|v| v.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let n = v.len().max(1) as f64;
        let mut pts = vec![format!("{:.1},{:.1}", f.px(f.x.0), f.py(0.0))];
        for (i, x) in v.iter().enumerate() {
            pts.push(format!("{:.1},{:.1}", f.px(*x), f.py(i as f64 / n)));
            pts.push(format!("{:.1},{:.1}", f.px(*x), f.py((i + 1) as f64 / n)));
        }
        pts.push(format!("{:.1},{:.1}", f.px(f.x.1), f.py(if v.is_empty() { 0.0 } else { 1.0 })));
        s += &format!(
            "<polyline class=\"series\" data-name=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\" points=\"{}\"/>\n",
            escape(&series.name),
            COLORS[k % COLORS.len()],
            pts.join(" ")
        );
        legend(&mut s, k, &format!("{} ({})", series.name, v.len()));
    }
    s + "</svg>\n"
}

/// One series of dots per variant, y against x.
pub fn scatter(title: &str, x_label: &str, y_label: &str, series: &[Series<(f64, f64)>]) -> String {
    let pts: Vec<(f64, f64)> =
        series.iter().flat_map(|s| s.data.iter().copied()).filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
    let bound = |f: fn(&(f64, f64)) -> f64| {
        let lo = pts.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = pts.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        if pts.is_empty() {
            (0.0, 1.0)
        } else {
            (lo, hi)
        }
    };
    let (fr, mut s) = axes(title, x_label, y_label, bound(|p| p.0), bound(|p| p.1));
    for (k, series) in series.iter().enumerate() {
        s += &format!(
            "<g class=\"series\" data-name=\"{}\" fill=\"{}\">",
            escape(&series.name),
            COLORS[k % COLORS.len()]
        );
        for (x, y) in series.data.iter().filter(|(x, y)| x.is_finite() && y.is_finite()) {
            s += &format!("<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill-opacity=\"0.6\"/>", fr.px(*x), fr.py(*y));
        }
        s += "</g>\n";
        legend(&mut s, k, &series.name);
    }
    s + "</svg>\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_series_per_variant_and_well_formed() {
        let series = vec![
            Series { name: "dina".into(), data: vec![0.2, 0.9, 0.5] },
            Series { name: "a<b".into(), data: vec![0.1, f64::NAN] },
        ];
        let svg = ecdf("F1", "contact F1", &series);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("class=\"series\"").count(), 2);
        assert!(svg.contains("data-name=\"a&lt;b\""));
        // Every opened element is closed (a rough well-formedness check).
        assert_eq!(svg.matches("<g ").count(), svg.matches("</g>").count());
        let sc = scatter("F1 vs size", "size ratio", "F1", &[Series { name: "dina".into(), data: vec![(1.0, 0.5)] }]);
        assert_eq!(sc.matches("<circle").count(), 1);
        let (a, b, t) = ticks(0.03, 0.97);
        assert!(a <= 0.03 && b >= 0.97 && t.len() >= 3);
    }
}
