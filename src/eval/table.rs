//! The aggregate: means per variant in the paper's layout (`table.md`, `table.csv`), and SVG
//! plots beside them (the distribution of F1, V and the IBS difference per variant, and F1
//! against the target's size over the source's).

use super::results::Record;
use super::EvalError;
use crate::evaluate::Scores;
use crate::pipeline::VARIANTS;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// One variant's row: how many runs, and the means over the runs where each measure is defined
/// (`None` where it is defined in none).
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub variant: String,
    /// Pairs and seeds of the whole table (the same in every row).
    pub pairs: usize,
    pub seeds: usize,
    /// Runs with scores, runs that failed, and runs whose F1 is undefined (no demo contact).
    pub runs: usize,
    pub failed: usize,
    pub f1_undefined: usize,
    pub precision: Option<f64>,
    pub recall: Option<f64>,
    pub f1: Option<f64>,
    pub penetration_cm3: Option<f64>,
    pub dv_cm3: Option<f64>,
    pub ibs_difference: Option<f64>,
    pub ibs_zhao: Option<f64>,
}

impl Row {
    fn means(&self) -> [Option<f64>; 7] {
        [self.precision, self.recall, self.f1, self.penetration_cm3, self.dv_cm3, self.ibs_difference, self.ibs_zhao]
    }
}

/// What was written: the rows, and the markdown of `table.md`.
#[derive(Clone, Debug)]
pub struct Table {
    pub rows: Vec<Row>,
    pub markdown: String,
}

/// The rows of `records` in `order` (the manifest's variants, then its library rows), or with
/// no order the known variants in the method's order, then those with settings.
pub fn rows(records: &[Record], order: Option<&[String]>) -> Vec<Row> {
    let mut by: BTreeMap<String, Vec<&Scores>> = BTreeMap::new();
    let mut failed: BTreeMap<String, usize> = BTreeMap::new();
    for r in records {
        match &r.scores {
            Some(s) => by.entry(r.variant.clone()).or_default().push(s),
            None => *failed.entry(r.variant.clone()).or_default() += 1,
        }
    }
    let (pairs, seeds) = counts(records);
    let names: Vec<String> = match order {
        // The manifest's variants, then its library jobs' row.
        Some(o) => {
            let mut names = o.to_vec();
            let libraries: BTreeSet<&String> =
                records.iter().map(|r| &r.variant).filter(|v| v.starts_with("library")).collect();
            names.extend(libraries.into_iter().cloned());
            names
        }
        // The known variants in their order, then those with settings (`dina@starts=3`).
        None => {
            let mut names: Vec<String> =
                VARIANTS.iter().map(|v| v.name.to_string()).filter(|n| by.contains_key(n)).collect();
            names.extend(by.keys().filter(|n| !names.contains(n)).cloned().collect::<Vec<_>>());
            names
        }
    };
    // Means over the runs where the measure is defined (an F1 with no demo contact is not).
    let mean = |v: &[&Scores], f: fn(&Scores) -> Option<f64>| {
        let xs: Vec<f64> = v.iter().filter_map(|s| f(s)).filter(|x| x.is_finite()).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        (!xs.is_empty() && mean.is_finite()).then_some(mean)
    };
    names
        .into_iter()
        .map(|n| {
            let v = by.get(&n).cloned().unwrap_or_default();
            Row {
                pairs,
                seeds,
                runs: v.len(),
                failed: failed.get(&n).copied().unwrap_or(0),
                f1_undefined: v.iter().filter(|s| s.f1.is_none()).count(),
                precision: mean(&v, |s| s.precision),
                recall: mean(&v, |s| s.recall),
                f1: mean(&v, |s| s.f1),
                penetration_cm3: mean(&v, |s| Some(s.penetration_cm3)),
                dv_cm3: mean(&v, |s| Some(s.dv_cm3)),
                ibs_difference: mean(&v, |s| s.ibs_difference),
                ibs_zhao: mean(&v, |s| s.ibs_zhao),
                variant: n,
            }
        })
        .collect()
}

/// How many pairs and seeds `records` cover.
fn counts(records: &[Record]) -> (usize, usize) {
    let pairs = records.iter().map(|r| r.pair).collect::<BTreeSet<_>>().len();
    let seeds = records.iter().map(|r| r.seed).collect::<BTreeSet<_>>().len();
    (pairs, seeds)
}

/// `table.md`'s text: the rows, then what each variant is. `source` names the evaluation (the
/// manifest, or `merged`); `pairs` and `seeds` are what the records cover.
pub fn markdown(rows: &[Row], (pairs, seeds): (usize, usize), source: &str) -> String {
    let mut md = format!(
        "Evaluation of {source}: {pairs} pairs, {seeds} seed(s); means over the runs of each variant.\n\n\
         | variant | runs | failed | F1 undefined | precision | recall | F1 | V (cm^3) | abs dV (cm^3) | IBS difference | IBS difference [15] |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        md += &format!(
            "| {} | {} | {} | {} | {} |\n",
            r.variant,
            r.runs,
            r.failed,
            r.f1_undefined,
            // A mean over no defined run is "n/a", not NaN.
            r.means()
                .iter()
                .zip([3, 3, 3, 2, 2, 4, 4])
                .map(|(c, p)| c.map_or("n/a".into(), |c| format!("{c:.p$}")))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
    md += "\nVariants: ";
    if rows.iter().any(|r| r.variant.starts_with("library")) {
        md += "`library` (and `library:NAME`) a target against a library of demos (dina's defaults from every demo, the winner by the lowest final objective per ITF point, scored against its own demo); ";
    }
    md += &VARIANTS.iter().map(|v| format!("`{}` {}", v.name, v.about)).collect::<Vec<_>>().join("; ");
    md += ".\n";
    md
}

/// `table.csv`'s text (an undefined mean is an empty field).
pub fn csv(rows: &[Row]) -> String {
    let mut csv = String::from(
        "variant,pairs,seeds,runs,failed,f1_undefined,precision,recall,f1,penetration_cm3,dv_cm3,ibs_difference,ibs_zhao\n",
    );
    for r in rows {
        csv += &format!(
            "{},{},{},{},{},{},{}\n",
            r.variant,
            r.pairs,
            r.seeds,
            r.runs,
            r.failed,
            r.f1_undefined,
            r.means().iter().map(|c| c.map_or(String::new(), |c| format!("{c:.6}"))).collect::<Vec<_>>().join(",")
        );
    }
    csv
}

/// Means per variant, in the paper's layout (markdown and CSV), and the plots, written to `out`.
pub(super) fn write_tables(
    out: &Path,
    records: &[Record],
    order: Option<&[String]>,
    source: &str,
) -> Result<Table, EvalError> {
    let rows = rows(records, order);
    let md = markdown(&rows, counts(records), source);
    for (name, text) in [("table.md", &md), ("table.csv", &csv(&rows))] {
        std::fs::write(out.join(name), text).map_err(|e| EvalError::output(&out.join(name), "cannot write", e))?;
    }
    let names: Vec<String> = rows.iter().map(|r| r.variant.clone()).collect();
    write_plots(out, records, &names)?;
    Ok(Table { rows, markdown: md })
}

/// The SVG plots beside the tables: the distribution of F1, V and the IBS difference per
/// variant, and F1 against the target's size over the source's.
fn write_plots(out: &Path, records: &[Record], names: &[String]) -> Result<(), EvalError> {
    use crate::plots::{ecdf, scatter, Series};
    // One series per variant, of what `f` finds in each of its records.
    fn per_variant<T>(records: &[Record], names: &[String], f: impl Fn(&Record) -> Option<T>) -> Vec<Series<T>> {
        names
            .iter()
            .map(|n| Series {
                name: n.clone(),
                data: records.iter().filter(|r| &r.variant == n).filter_map(&f).collect(),
            })
            .collect()
    }
    let series = |f: fn(&Scores) -> Option<f64>| per_variant(records, names, |r| r.scores.as_ref().and_then(f));
    let points = per_variant(records, names, |r| Some((r.size_ratio?, r.scores.as_ref()?.f1?)));
    let plots = [
        ("plot_f1.svg", ecdf("Contact F1 per variant", "contact F1 (2 mm)", &series(|s| s.f1))),
        (
            "plot_penetration.svg",
            ecdf("Penetration volume per variant", "V (cm^3, 5 mm voxels)", &series(|s| Some(s.penetration_cm3))),
        ),
        ("plot_ibs.svg", ecdf("IBS difference per variant", "IBS difference", &series(|s| s.ibs_difference))),
        (
            "plot_f1_vs_size.svg",
            scatter("F1 against the target's size", "target size / source size", "contact F1", &points),
        ),
    ];
    for (name, svg) in plots {
        std::fs::write(out.join(name), svg).map_err(|e| EvalError::output(&out.join(name), "cannot write", e))?;
    }
    Ok(())
}
