//! JSON export of a computed interface, for checking by outside tools.
//!
//! Layout: `anchor_samples`, `source_samples`, `shell` (lists of [x, y, z]); `itf` (indices into
//! `anchor_samples`), `itf_distance` (metres, aligned with `itf`); `ibs` with `vertices`,
//! `triangles` (indices into `ibs.vertices`) and `pairs` (per triangle, [anchor sample index,
//! source sample index]); and `settings`.

use crate::geometry::Point3;
use crate::interface::{Interaction, InterfaceSettings};
use serde::Serialize;

#[derive(Serialize)]
pub struct IbsJson {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    pub pairs: Vec<[u32; 2]>,
}

#[derive(Serialize)]
pub struct SettingsJson {
    pub anchor_samples: usize,
    pub source_samples: usize,
    pub seed: u64,
}

#[derive(Serialize)]
pub struct InterfaceJson {
    pub dina_version: &'static str,
    pub settings: SettingsJson,
    pub anchor_samples: Vec<[f64; 3]>,
    pub source_samples: Vec<[f64; 3]>,
    pub shell: Vec<[f64; 3]>,
    pub itf: Vec<u32>,
    pub itf_distance: Vec<f64>,
    pub ibs: IbsJson,
}

fn arrays(points: &[Point3<f64>]) -> Vec<[f64; 3]> {
    points.iter().map(|p| [p.x, p.y, p.z]).collect()
}

pub fn interface_json(interaction: &Interaction, settings: &InterfaceSettings) -> InterfaceJson {
    InterfaceJson {
        dina_version: env!("CARGO_PKG_VERSION"),
        settings: SettingsJson {
            anchor_samples: settings.anchor_samples,
            source_samples: settings.source_samples,
            seed: settings.seed,
        },
        anchor_samples: arrays(&interaction.anchor_samples.points),
        source_samples: arrays(&interaction.source_samples.points),
        shell: arrays(&interaction.ibs.shell),
        itf: interaction.itf.indices.clone(),
        itf_distance: interaction.itf.distance.clone(),
        ibs: IbsJson {
            vertices: arrays(&interaction.ibs.vertices),
            triangles: interaction.ibs.triangles.clone(),
            pairs: interaction.ibs.pairs.clone(),
        },
    }
}
