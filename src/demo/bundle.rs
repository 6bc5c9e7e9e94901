//! A run's inputs packed with their files: the demo (settings included), the target, and the
//! bytes of every input file, so that the bundle alone runs the same analogy again on another
//! machine (`dina replay` reads it back out of a recording). JSON, with the files in base64.

use super::{Anchor, Demo, HandSource, MeshSource, Object};
use base64::Engine as _;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The format's name and version, checked on reading.
pub const FORMAT: &str = "dina-replay/2";

#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BundleError(pub String);

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Bundle {
    pub format: String,
    pub dina_version: String,
    pub git_commit: String,
    /// The demo, its file paths replaced by keys of `files`.
    pub demo: Demo,
    pub target: Object,
    pub target_name: String,
    /// Input files by key, base64.
    pub files: BTreeMap<String, String>,
    /// The weld tolerance the meshes were loaded with (`dina run --weld-tolerance`).
    #[serde(default = "default_weld_tolerance")]
    pub weld_tolerance: f64,
    /// The variant of the method the run took (`dina run --variant`) without its settings, which
    /// `demo` holds already ([`crate::pipeline::Variant::base_spec`]). Left out when it is the
    /// default, `dina`, and read as `dina` when missing.
    #[serde(default = "default_variant", skip_serializing_if = "is_default_variant")]
    pub variant: String,
}

fn default_variant() -> String {
    "dina".into()
}

fn is_default_variant(v: &str) -> bool {
    v == "dina"
}

fn default_weld_tolerance() -> f64 {
    crate::mesh::load::DEFAULT_WELD_TOLERANCE
}

fn err(message: String) -> BundleError {
    BundleError(message)
}

/// What follows a role in the key of a mesh file's buffer file (`target.buffers/mesh.bin`).
pub const BUFFERS: &str = ".buffers/";

/// Stores `path`'s bytes under `key`; returns the key as the new path.
fn store(files: &mut BTreeMap<String, String>, key: String, path: &Path) -> Result<PathBuf, BundleError> {
    let bytes = std::fs::read(path)
        .map_err(|e| err(format!("{}: cannot read it to store in the recording ({e})", path.display())))?;
    files.insert(key.clone(), base64::engine::general_purpose::STANDARD.encode(bytes));
    Ok(PathBuf::from(key))
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default()
}

fn pack_object(files: &mut BTreeMap<String, String>, role: &str, o: &Object) -> Result<Object, BundleError> {
    Ok(match &o.mesh {
        MeshSource::Builtin(_) => o.clone(),
        MeshSource::File(path) => {
            // A .gltf's buffer files are unpacked beside it under their own names, where its
            // URIs find them (one in a subfolder is not: the replay says it is missing).
            for file in crate::mesh::load::companion_files(path) {
                let name = file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                store(files, format!("{role}{BUFFERS}{name}"), &file)?;
            }
            Object {
                mesh: MeshSource::File(store(files, format!("{role}.{}", extension(path)), path)?),
                transform: o.transform,
            }
        }
        MeshSource::Memory { name, mesh } => {
            // PLY keeps the vertex order and writes coordinates that read back exactly.
            let text = crate::mesh::write::ply_text(mesh, &format!("{name}, given in memory"));
            let key = format!("{role}.ply");
            files.insert(key.clone(), base64::engine::general_purpose::STANDARD.encode(text));
            Object { mesh: MeshSource::File(PathBuf::from(key)), transform: o.transform }
        }
    })
}

impl Bundle {
    /// `variant`: the variant's base spec (`dina` for the default method).
    pub fn pack(
        demo: &Demo,
        target: &Object,
        target_name: &str,
        weld_tolerance: f64,
        variant: &str,
    ) -> Result<Self, BundleError> {
        let mut files = BTreeMap::new();
        let mut packed = demo.clone();
        packed.anchor = match &demo.anchor {
            Anchor::Rigid(o) => Anchor::Rigid(pack_object(&mut files, "anchor", o)?),
            Anchor::Hand(h) => {
                let mut h = h.clone();
                h.hand = match &h.hand {
                    HandSource::Builtin => HandSource::Builtin,
                    HandSource::Mano { path, betas, components, space } => HandSource::Mano {
                        path: store(&mut files, "hand.pkl".into(), path)?,
                        betas: betas.clone(),
                        components: *components,
                        space: *space,
                    },
                    HandSource::Skinned(path) => {
                        // A skinned-hand/1 JSON names its mesh relative to itself: store both
                        // (an UmeTrack model holds its mesh).
                        if let Some(mesh_path) = crate::hand::file::named_mesh(path).map_err(|e| err(e.to_string()))? {
                            store(&mut files, format!("hand_mesh.{}", extension(&mesh_path)), &mesh_path)?;
                        }
                        HandSource::Skinned(store(&mut files, "hand.json".into(), path)?)
                    }
                };
                Anchor::Hand(h)
            }
        };
        packed.source = pack_object(&mut files, "source", &demo.source)?;
        Ok(Self {
            format: FORMAT.into(),
            dina_version: env!("CARGO_PKG_VERSION").into(),
            git_commit: env!("DINA_GIT_COMMIT").into(),
            demo: packed,
            target: pack_object(&mut files, "target", target)?,
            target_name: target_name.into(),
            files,
            weld_tolerance,
            variant: variant.into(),
        })
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Reads a bundle; `origin` names it in errors.
    pub fn from_json(text: &str, origin: &Path) -> Result<Self, BundleError> {
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| err(format!("{}: the replay plan cannot be read ({e})", origin.display())))?;
        let format = value["format"].as_str().unwrap_or("none");
        if format != FORMAT {
            return Err(err(format!(
                "{}: replay plan format '{format}', this dina reads '{FORMAT}' (record it again with this dina)",
                origin.display()
            )));
        }
        let mut value = value;
        // Plans recorded before DINA had its own ITF sample ran DINA on RINA's points: they
        // replay as they ran.
        if let Some(objective) = value.pointer_mut("/demo/objective").and_then(|o| o.as_object_mut()) {
            if !objective.contains_key("dina_max_itf_points") {
                if let Some(n) = objective.get("max_itf_points").cloned() {
                    objective.insert("dina_max_itf_points".into(), n);
                }
            }
            // Plans recorded before DINA weighed its ITF points ran it with Eq. 2's equal weights
            // and RINA's L_PEN weight.
            objective.entry("dina_itf_falloff").or_insert(0.0.into());
            objective.entry("dina_pen_scale").or_insert(1.0.into());
        }
        let bundle: Self = serde_json::from_value(value)
            .map_err(|e| err(format!("{}: the replay plan cannot be read ({e})", origin.display())))?;
        // A plan's settings are a demo file's: within the same bounds.
        bundle.demo.check().map_err(|e| err(format!("{}: the replay plan's settings: {e}", origin.display())))?;
        Ok(bundle)
    }

    /// Writes the files into `dir` and returns the demo and target pointing at them; the demo's
    /// path becomes `origin` (the recording).
    pub fn unpack(&self, dir: &Path, origin: &Path) -> Result<(Demo, Object), BundleError> {
        let io = |e: std::io::Error| err(format!("{}: {e}", dir.display()));
        std::fs::create_dir_all(dir).map_err(io)?;
        let mut paths = BTreeMap::new();
        for (name, data) in &self.files {
            let bytes = base64::engine::general_purpose::STANDARD
                .decode(data)
                .map_err(|e| err(format!("{}: input file {name} is damaged ({e})", origin.display())))?;
            let file = Path::new(name).file_name().ok_or_else(|| err(format!("bad input name {name}")))?;
            let path = dir.join(file);
            if paths.values().any(|p| p == &path) {
                return Err(err(format!(
                    "{}: two of its input files are named {} (a buffer file of a .gltf and another input): rename the buffer file, or use a .glb",
                    origin.display(),
                    file.to_string_lossy()
                )));
            }
            std::fs::write(&path, bytes).map_err(io)?;
            paths.insert(PathBuf::from(name), path);
        }
        let find = |key: &PathBuf| {
            paths
                .get(key)
                .cloned()
                .ok_or_else(|| err(format!("{}: the recording lacks input {}", origin.display(), key.display())))
        };
        let object = |o: &Object| -> Result<Object, BundleError> {
            Ok(match &o.mesh {
                MeshSource::Builtin(_) => o.clone(),
                MeshSource::File(key) => Object { mesh: MeshSource::File(find(key)?), transform: o.transform },
                MeshSource::Memory { .. } => o.clone(),
            })
        };
        let mut demo = self.demo.clone();
        demo.path = origin.to_path_buf();
        demo.anchor = match &self.demo.anchor {
            Anchor::Rigid(o) => Anchor::Rigid(object(o)?),
            Anchor::Hand(h) => {
                let mut h = h.clone();
                h.hand = match &h.hand {
                    HandSource::Builtin => HandSource::Builtin,
                    HandSource::Mano { path, betas, components, space } => HandSource::Mano {
                        path: find(path)?,
                        betas: betas.clone(),
                        components: *components,
                        space: *space,
                    },
                    HandSource::Skinned(key) => {
                        let path = find(key)?;
                        let text = crate::text::read_text(&path).map_err(io)?;
                        let mut json: serde_json::Value =
                            serde_json::from_str(&text).map_err(|e| err(format!("{}: {e}", path.display())))?;
                        if !crate::hand::umetrack::is_umetrack(&json) {
                            let mesh = self.files.keys().find(|k| k.starts_with("hand_mesh.")).ok_or_else(|| {
                                err(format!("{}: the recording lacks the hand's mesh", origin.display()))
                            })?;
                            json["mesh"] = mesh.clone().into();
                            std::fs::write(&path, json.to_string()).map_err(io)?;
                        }
                        HandSource::Skinned(path)
                    }
                };
                Anchor::Hand(h)
            }
        };
        demo.source = object(&self.demo.source)?;
        Ok((demo, object(&self.target)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plan written before a setting existed replays with the value that setting had then.
    #[test]
    fn old_plans_replay_with_the_settings_they_ran_with() {
        let demo = Demo::parse(super::super::BUILTIN_RIGID_DEMO, "builtin.toml".as_ref()).unwrap();
        let plan = Bundle {
            format: FORMAT.into(),
            dina_version: String::new(),
            git_commit: String::new(),
            demo: demo.clone(),
            target: demo.source.clone(),
            target_name: "t".into(),
            files: BTreeMap::new(),
            weld_tolerance: 1e-4,
            variant: "dina".into(),
        };
        let mut value: serde_json::Value = serde_json::from_str(&plan.to_json()).unwrap();
        let objective = value.pointer_mut("/demo/objective").unwrap().as_object_mut().unwrap();
        for key in ["dina_max_itf_points", "dina_itf_falloff", "dina_pen_scale"] {
            assert!(objective.remove(key).is_some(), "{key}");
        }
        assert!(value.as_object_mut().unwrap().remove("weld_tolerance").is_some());
        let old = Bundle::from_json(&value.to_string(), "old.rrd".as_ref()).unwrap();
        assert_eq!(old.weld_tolerance, crate::mesh::load::DEFAULT_WELD_TOLERANCE);
        assert_eq!(Bundle::from_json(&plan.to_json(), "new.rrd".as_ref()).unwrap().weld_tolerance, 1e-4);
        let o = &old.demo.objective;
        assert_eq!((o.dina_max_itf_points, o.dina_itf_falloff, o.dina_pen_scale), (o.max_itf_points, 0.0, 1.0));
        // A plan of today's reads back as written; the default method is not written, another
        // variant is.
        assert_eq!(Bundle::from_json(&plan.to_json(), "new.rrd".as_ref()).unwrap().demo, demo);
        assert!(!plan.to_json().contains("\"variant\""));
        assert_eq!(old.variant, "dina");
        let rigid = Bundle { variant: "one_step@0.5".into(), ..plan };
        assert_eq!(Bundle::from_json(&rigid.to_json(), "v.rrd".as_ref()).unwrap().variant, "one_step@0.5");
    }
}
