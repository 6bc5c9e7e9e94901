//! `dina replay FILE.rrd`: runs a recorded `dina run` again from what the recording holds (the
//! resolved settings and the input files themselves, in the `inputs/replay` document) and
//! compares every loss value with the recorded one, bit for bit.

use super::run::{execute, LossSample, Prepared, RunArgs};
use anyhow::{anyhow, bail, Context};
use base64::Engine as _;
use clap::Args;
use dina::demo::{Anchor, Demo, HandAnchor, HandSource, InterfaceConfig, MeshSource, Object, ObjectiveConfig};
use dina::geometry::Matrix4;
use dina::optimise::dina::DinaSettings;
use dina::optimise::rina::RinaSettings;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// A recording made by `dina run --record`.
    recording: PathBuf,
    /// Record the replay too.
    #[arg(long)]
    record: Option<PathBuf>,
}

const FORMAT: &str = "dina-replay/1";

#[derive(Serialize, Deserialize)]
struct Plan {
    format: String,
    dina_version: String,
    git_commit: String,
    interface: InterfaceConfig,
    objective: ObjectiveConfig,
    rina: RinaSettings,
    dina: DinaSettings,
    anchor: PlanAnchor,
    source: PlanObject,
    target: PlanObject,
    target_name: String,
    /// Input files by name, base64.
    files: BTreeMap<String, String>,
}

#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum PlanAnchor {
    Rigid {
        object: PlanObject,
    },
    Hand {
        /// `hand.json` in `files`, or none for the built-in hand.
        skinned: Option<String>,
        /// A MANO model: `hand.pkl` in `files`, its betas and PCA components.
        #[serde(default)]
        mano: Option<(String, Vec<f64>, usize)>,
        left: Option<bool>,
        transform: [[f64; 4]; 4],
        pose_degrees: Vec<(String, f64)>,
    },
}

#[derive(Serialize, Deserialize)]
struct PlanObject {
    /// A built-in name, or a key of `files`.
    builtin: Option<String>,
    file: Option<String>,
    transform: [[f64; 4]; 4],
}

fn rows(m: &Matrix4<f64>) -> [[f64; 4]; 4] {
    [0, 1, 2, 3].map(|r| [0, 1, 2, 3].map(|c| m[(r, c)]))
}

fn matrix(r: &[[f64; 4]; 4]) -> Matrix4<f64> {
    Matrix4::from_fn(|i, j| r[i][j])
}

fn encode(files: &mut BTreeMap<String, String>, key: String, path: &Path) -> anyhow::Result<String> {
    let bytes =
        std::fs::read(path).with_context(|| format!("{}: cannot read it to store in the recording", path.display()))?;
    files.insert(key.clone(), base64::engine::general_purpose::STANDARD.encode(bytes));
    Ok(key)
}

fn plan_object(files: &mut BTreeMap<String, String>, role: &str, o: &Object) -> anyhow::Result<PlanObject> {
    Ok(match &o.mesh {
        MeshSource::Builtin(name) => {
            PlanObject { builtin: Some(name.clone()), file: None, transform: rows(&o.transform) }
        }
        MeshSource::File(path) => {
            let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
            let key = encode(files, format!("{role}.{ext}"), path)?;
            PlanObject { builtin: None, file: Some(key), transform: rows(&o.transform) }
        }
    })
}

/// The `inputs/replay` document of a run: settings and input files (JSON).
pub fn plan(demo: &Demo, target: &Object, target_name: &str) -> anyhow::Result<String> {
    let mut files = BTreeMap::new();
    let anchor = match &demo.anchor {
        Anchor::Rigid(o) => PlanAnchor::Rigid { object: plan_object(&mut files, "anchor", o)? },
        Anchor::Hand(h) => {
            let mut mano = None;
            let skinned = match &h.hand {
                HandSource::Builtin => None,
                HandSource::Mano { path, betas, components } => {
                    mano = Some((encode(&mut files, "hand.pkl".into(), path)?, betas.clone(), *components));
                    None
                }
                HandSource::Skinned(path) => {
                    // The JSON names its mesh relative to itself: store both.
                    let text =
                        std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
                    let json: serde_json::Value = serde_json::from_str(&text)?;
                    let mesh = json["mesh"].as_str().ok_or_else(|| anyhow!("{}: no mesh", path.display()))?;
                    let mesh_path = path.parent().unwrap_or(Path::new(".")).join(mesh);
                    encode(&mut files, "hand_mesh.obj".into(), &mesh_path)?;
                    Some(encode(&mut files, "hand.json".into(), path)?)
                }
            };
            PlanAnchor::Hand {
                skinned,
                mano,
                left: h.side.map(|s| s == dina::hand::Side::Left),
                transform: rows(&h.transform),
                pose_degrees: h.pose_degrees.clone(),
            }
        }
    };
    let plan = Plan {
        format: FORMAT.into(),
        dina_version: env!("CARGO_PKG_VERSION").into(),
        git_commit: env!("DINA_GIT_COMMIT").into(),
        interface: demo.interface.clone(),
        objective: demo.objective.clone(),
        rina: demo.rina.clone(),
        dina: demo.dina.clone(),
        source: plan_object(&mut files, "source", &demo.source)?,
        target: plan_object(&mut files, "target", target)?,
        anchor,
        target_name: target_name.into(),
        files,
    };
    Ok(serde_json::to_string(&plan)?)
}

/// Writes the plan's files into `dir` and rebuilds the demo and target from them.
fn materialise(plan: &Plan, dir: &Path, recording: &Path) -> anyhow::Result<Prepared> {
    std::fs::create_dir_all(dir)?;
    let mut paths = BTreeMap::new();
    for (name, data) in &plan.files {
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| anyhow!("{}: input file {name} is damaged ({e})", recording.display()))?;
        let path = dir.join(Path::new(name).file_name().ok_or_else(|| anyhow!("bad input name {name}"))?);
        std::fs::write(&path, bytes)?;
        paths.insert(name.clone(), path);
    }
    let object = |o: &PlanObject| -> anyhow::Result<Object> {
        let mesh = match (&o.builtin, &o.file) {
            (Some(b), _) => MeshSource::Builtin(b.clone()),
            (None, Some(f)) => {
                MeshSource::File(paths.get(f).cloned().ok_or_else(|| anyhow!("the recording lacks input {f}"))?)
            }
            (None, None) => bail!("the recording's replay plan names no mesh"),
        };
        Ok(Object { mesh, transform: matrix(&o.transform) })
    };
    let anchor = match &plan.anchor {
        PlanAnchor::Rigid { object: o } => Anchor::Rigid(object(o)?),
        PlanAnchor::Hand { skinned, mano, left, transform, pose_degrees } => {
            let hand = match (skinned, mano) {
                (None, Some((key, betas, components))) => HandSource::Mano {
                    path: paths.get(key).cloned().ok_or_else(|| anyhow!("the recording lacks {key}"))?,
                    betas: betas.clone(),
                    components: *components,
                },
                (None, None) => HandSource::Builtin,
                (Some(key), _) => {
                    let path = paths.get(key).cloned().ok_or_else(|| anyhow!("the recording lacks {key}"))?;
                    let mut json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path)?)?;
                    json["mesh"] = "hand_mesh.obj".into();
                    std::fs::write(&path, json.to_string())?;
                    HandSource::Skinned(path)
                }
            };
            let side = left.map(|l| if l { dina::hand::Side::Left } else { dina::hand::Side::Right });
            Anchor::Hand(HandAnchor { hand, side, transform: matrix(transform), pose_degrees: pose_degrees.clone() })
        }
    };
    let demo = Demo {
        path: recording.to_path_buf(),
        anchor,
        source: object(&plan.source)?,
        interface: plan.interface.clone(),
        objective: plan.objective.clone(),
        rina: plan.rina.clone(),
        dina: plan.dina.clone(),
    };
    Ok(Prepared { demo, target: Some(object(&plan.target)?), target_name: plan.target_name.clone() })
}

/// A recorded loss value the replay does not reproduce: step, entity, recorded, replayed.
type Difference = (i64, String, f64, Option<f64>);

/// How many recorded loss values were compared, the first (by step) that the replay does not
/// reproduce bit for bit, and how many differ.
fn first_difference(
    recorded: &BTreeMap<String, Vec<(i64, f64)>>,
    replayed: &[LossSample],
) -> (usize, Option<Difference>, usize) {
    let now: BTreeMap<(&str, i64), f64> = replayed.iter().map(|(e, s, v)| ((e.as_str(), *s), *v)).collect();
    let (mut compared, mut differing, mut first) = (0, 0, None::<Difference>);
    for (entity, values) in recorded.iter().filter(|(e, _)| e.starts_with("/loss/")) {
        for &(step, v) in values {
            compared += 1;
            let got = now.get(&(entity.as_str(), step)).copied();
            if got.map(f64::to_bits) != Some(v.to_bits()) {
                differing += 1;
                if first.as_ref().is_none_or(|f| step < f.0) {
                    first = Some((step, entity.clone(), v, got));
                }
            }
        }
    }
    (compared, first, differing)
}

pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    let contents = dina::recorder::read::read_recording(&args.recording)?;
    let text = contents.documents.get("/inputs/replay").ok_or_else(|| {
        anyhow!(
            "{}: holds no replay plan (inputs/replay); only recordings of `dina run` made by dina 0.1 or later can be replayed",
            args.recording.display()
        )
    })?;
    let plan: Plan = serde_json::from_str(text)
        .map_err(|e| anyhow!("{}: the replay plan cannot be read ({e})", args.recording.display()))?;
    if plan.format != FORMAT {
        bail!("{}: replay plan format '{}', this dina reads '{FORMAT}'", args.recording.display(), plan.format);
    }
    if plan.git_commit != env!("DINA_GIT_COMMIT") {
        eprintln!(
            "note: recorded by dina {} (commit {}), replayed by dina {} (commit {}): results may differ",
            plan.dina_version,
            plan.git_commit,
            env!("CARGO_PKG_VERSION"),
            env!("DINA_GIT_COMMIT")
        );
    }
    let dir = std::env::temp_dir().join(format!("dina-replay-{}", std::process::id()));
    let prepared = materialise(&plan, &dir, &args.recording);
    let result = prepared.and_then(|p| execute(&RunArgs::defaults(args.record.clone()), p));
    let _ = std::fs::remove_dir_all(&dir);
    let replayed = result?;
    let (compared, first, differing) = first_difference(&contents.scalars, &replayed);
    say!("# dina replay\n- recording: {}", args.recording.display());
    match first {
        None if compared > 0 => {
            say!("- identical: all {compared} recorded loss values reproduced bit for bit");
            Ok(())
        }
        None => bail!("{}: holds no loss values to compare", args.recording.display()),
        Some((step, entity, was, now)) => {
            let now = now.map_or("nothing".to_string(), |v| format!("{v:e}"));
            say!("- differs: {differing} of {compared} loss values; first at step {step}, {entity}: recorded {was:e}, replayed {now}");
            bail!("the replay differs from the recording (first at step {step})")
        }
    }
}
