//! `dina grasp`: authors a hand demo. The hand approaches the object, its fingers close until
//! they touch it, and a demo file comes out (see [`dina::grasp`]).

use super::inputs;
use anyhow::{anyhow, bail, Context};
use clap::Args;
use dina::analogy::surface_centroid;
use dina::demo::{hand_demo_toml, HandAnchor, HandSource, MeshSource, Object};
use dina::distance::SurfaceDistance;
use dina::geometry::{Matrix4, Vector3};
use dina::grasp::{grasp, measure, preshape, Grasp, GraspSettings, GraspType};
use dina::hand::collision::SelfCollision;
use dina::hand::kinematics::posed_mesh;
use dina::hand::{HandModel, Side};
use dina::mesh::load::DEFAULT_WELD_TOLERANCE;
use dina::mesh::Mesh;
use dina::outputs::{Files, Written};
use dina::recorder::scene::{mesh_message, ANCHOR_COLOR, SOURCE_COLOR};
use dina::recorder::{paths, Clock, Layout, Message, Recorder, Sink};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct GraspArgs {
    /// The hand: `builtin` or a hand .json file (skinned-hand/1 or an UmeTrack model).
    #[arg(long, default_value = "builtin")]
    hand: String,
    /// Which hand: right, or left (a right-hand model is mirrored).
    #[arg(long, default_value = "right")]
    side: String,
    /// The object grasped (the demo's source): a mesh file or builtin:NAME.
    #[arg(long, default_value = "builtin:can")]
    object: String,
    /// The object's world transform: 16 numbers, row-major, or a file holding them.
    #[arg(long, allow_hyphen_values = true)]
    object_transform: Option<String>,
    /// Where the palm comes from: a direction x,y,z from the object's centroid.
    #[arg(long, default_value = "1,0,0", allow_hyphen_values = true)]
    from: String,
    /// Where the fingers point: a direction x,y,z (made perpendicular to --from). Without it the
    /// hand is tried at 12 rolls about --from and the grasp that best does what its type asks is kept.
    #[arg(long, allow_hyphen_values = true)]
    fingers: Option<String>,
    /// The grasp type (Feix et al.'s GRASP taxonomy): wrap (power grasp, the thumb opposing the
    /// fingers), pinch (thumb and index), tripod (thumb, index, middle), lateral (thumb on the side
    /// of the index), hook (fingers only, for handles).
    #[arg(long, value_enum, default_value = "wrap")]
    grasp: GraspType,
    /// How far the fingers press into the object once they touch, millimetres (captured grasps
    /// penetrate their objects by a few millimetres).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    squeeze_mm: f64,
    /// The hand's placement as a 4x4 rigid transform instead of the automatic approach.
    #[arg(long, allow_hyphen_values = true)]
    hand_transform: Option<String>,
    /// Gap between hand and object after the approach, millimetres [default: 1 for wrap, whose
    /// palm touches the object, 3 for the others].
    #[arg(long, allow_hyphen_values = true)]
    clearance_mm: Option<f64>,
    /// The demo file to write.
    #[arg(long, short)]
    output: PathBuf,
    /// Also write a Rerun recording of the grasp (hand, object, contact vertices).
    #[arg(long)]
    record: Option<PathBuf>,
}

fn direction(flag: &str, text: &str) -> anyhow::Result<Vector3<f64>> {
    let v: Vec<f64> = text
        .split(',')
        .map(|w| w.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow!("{flag}: '{text}' is not three numbers x,y,z"))?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) || v.iter().all(|&x| x == 0.0) {
        bail!("{flag}: '{text}' must be three finite numbers x,y,z, not all zero");
    }
    Ok(within_range(Vector3::new(v[0], v[1], v[2])))
}

/// A direction scaled so that its length neither overflows nor underflows: only its direction
/// is used, and `1e200,1e200,0` (whose squares are infinite) or `1e-200,1e-200,0` (whose
/// squares are 0) mean `1,1,0`. Everyday directions are returned as they are.
fn within_range(v: Vector3<f64>) -> Vector3<f64> {
    let largest = v.amax();
    if (1e-100..=1e100).contains(&largest) {
        v
    } else {
        v / largest
    }
}

pub fn run(args: GraspArgs) -> anyhow::Result<()> {
    let setup = Setup::read(&args)?;
    let (model, settings) = (&setup.model, &setup.settings);
    // The clearance grid lets the closing skip hand vertices that are provably far.
    let surface = SurfaceDistance::new(&setup.mesh).with_clearance_grid(64);
    let result = match &args.hand_transform {
        Some(t) => grasp_placed(&args, &setup, &surface, t)?,
        None => grasp(model, &surface, &surface_centroid(&setup.mesh), &setup.from, setup.fingers.as_ref(), settings)
            .ok_or_else(|| {
                anyhow!("--from {}: the hand cannot reach {:.0} mm from the object along it (the object is too large for the hand, or it wraps round the approach); try another --from", args.from, setup.clearance_mm)
            })?,
    };
    let posed = posed_mesh(model, &result.placement, &result.articulation);
    check_grasp(&args, settings, &result)?;
    let volume_cm3 = {
        let hand = SurfaceDistance::new(&posed);
        dina::metrics::penetration_volume(&surface, &hand, dina::metrics::PENETRATION_VOXEL) * 1e6
    };
    let comment = comment(&args, &result, volume_cm3);
    let text = demo_text(&args, model, &result, setup.side, &setup.object.transform, &comment);
    std::fs::write(&args.output, text)
        .with_context(|| format!("{}: cannot write the demo file", args.output.display()))?;
    if let Some(r) = setup.recorder {
        record(r, &posed, &setup.mesh, &surface, &comment)?;
        if let Some(p) = &args.record {
            say!("recording: {}", p.display());
        }
    }
    say!("# dina grasp\n{comment}\ndemo: {}", args.output.display());
    let missing: Vec<&str> =
        args.grasp.required().iter().filter(|f| !result.touching.contains(f)).map(|f| f.name()).collect();
    if !missing.is_empty() {
        eprintln!(
            "warning: a {} grasp touches with the {}, but the {} do not reach the object; try another --from, --fingers or --grasp",
            args.grasp.name(),
            args.grasp.required().iter().map(|f| f.name()).collect::<Vec<_>>().join(", "),
            missing.join(", ")
        );
    }
    Ok(())
}

/// What `dina grasp` works from, read from the flags and checked once, with their warnings
/// printed, before the hand moves. The recording, if asked for, is started here.
struct Setup {
    side: Side,
    anchor: HandAnchor,
    model: HandModel,
    object: Object,
    mesh: Mesh,
    recorder: Option<Recorder>,
    clearance_mm: f64,
    settings: GraspSettings,
    from: Vector3<f64>,
    fingers: Option<Vector3<f64>>,
}

impl Setup {
    fn read(args: &GraspArgs) -> anyhow::Result<Self> {
        let hand_source = hand_source(&args.hand)?;
        let side: Side = args.side.parse().map_err(|e| anyhow::anyhow!("--side: {e}"))?;
        let (anchor, model) = super::inputs::hand_at_rest(hand_source, side, &args.hand)?;
        let object = Object {
            mesh: MeshSource::parse(&args.object, Path::new("")).map_err(|e| anyhow!("--object: {e}"))?,
            transform: inputs::transform("--object-transform", args.object_transform.as_deref())?,
        };
        let mut files = Files::default();
        files
            .hand("--hand", &anchor.hand)
            .object("--object", &object)
            .transform("--object-transform", args.object_transform.as_deref())
            .transform("--hand-transform", args.hand_transform.as_deref())
            .output("--output", Some(&args.output), Written::Demo)
            .output("--record", args.record.as_deref(), Written::Recording)
            .check()?;
        let clearance_mm = args.clearance_mm.unwrap_or(if args.grasp == GraspType::Wrap { 1.0 } else { 3.0 });
        anyhow::ensure!(
            clearance_mm > 0.0 && clearance_mm <= 100.0,
            "--clearance-mm {}: the palm's gap to the object before the fingers close, in millimetres, must be above 0 and at most 100",
            clearance_mm
        );
        let mesh = closed_mesh(args, &object)?;
        let recorder = match &args.record {
            Some(p) => Some(Recorder::start(&[Sink::File(p.clone())], "dina-grasp", Layout::Interface, 16 << 20)?),
            None => None,
        };
        anyhow::ensure!(
            args.squeeze_mm.is_finite() && (0.0..=10.0).contains(&args.squeeze_mm),
            "--squeeze-mm {}: how far the fingers press into the object, in millimetres, must be from 0 to 10",
            args.squeeze_mm
        );
        let settings = GraspSettings {
            grasp: args.grasp,
            palm_clearance: clearance_mm * 1e-3,
            squeeze: args.squeeze_mm * 1e-3,
            ..GraspSettings::default()
        };
        let (from, fingers) = directions(args)?;
        Ok(Setup { side, anchor, model, object, mesh, recorder, clearance_mm, settings, from, fingers })
    }
}

/// The hand `--hand` names: one whose joints the closing can move one by one.
fn hand_source(hand: &str) -> anyhow::Result<HandSource> {
    Ok(match hand {
        "builtin" => HandSource::Builtin,
        p if p.ends_with(".json") => HandSource::Skinned(PathBuf::from(p)),
        p if p.ends_with(".pkl") => bail!(
            "--hand: '{p}' is a MANO model; dina grasp closes the fingers joint by joint, which needs joint angles (the built-in hand or a skinned-hand/1 file), while a MANO hand's pose space is its PCA"
        ),
        p => bail!("--hand: '{p}' is neither builtin nor a hand .json file (skinned-hand/1 or UmeTrack)"),
    })
}

/// The object's mesh, with its warnings printed, checked to enclose a volume: the closing
/// needs an inside to stop at.
fn closed_mesh(args: &GraspArgs, object: &Object) -> anyhow::Result<Mesh> {
    let (mesh, mesh_warnings) = object.mesh(DEFAULT_WELD_TOLERANCE)?;
    for w in mesh_warnings {
        eprintln!("warning: {}: {w}", args.object);
    }
    let volume = dina::mesh::validate::signed_volume(&mesh).abs();
    anyhow::ensure!(
        volume > 1e-9,
        "--object {}: it encloses no volume ({:.3} mm^3; an open surface such as a single triangle): a grasp needs a closed object",
        args.object,
        volume * 1e9
    );
    Ok(mesh)
}

/// `--from` and `--fingers`, checked to cross.
fn directions(args: &GraspArgs) -> anyhow::Result<(Vector3<f64>, Option<Vector3<f64>>)> {
    let from = direction("--from", &args.from)?;
    let fingers = args.fingers.as_deref().map(|f| direction("--fingers", f)).transpose()?;
    if let Some(f) = &fingers {
        anyhow::ensure!(
            from.normalize().cross(&f.normalize()).norm() >= 1e-6,
            "--from {} and --fingers {}: parallel directions; the fingers must point across the approach",
            args.from,
            args.fingers.as_deref().unwrap_or_default()
        );
    }
    Ok((from, fingers))
}

/// The grasp from the placement `--hand-transform` gives (`text`): the hand pre-shaped there,
/// checked to start outside the object, and its fingers closed.
fn grasp_placed(args: &GraspArgs, setup: &Setup, surface: &SurfaceDistance, text: &str) -> anyhow::Result<Grasp> {
    let model = &setup.model;
    let m = inputs::transform("--hand-transform", Some(text))?;
    anyhow::ensure!(
        dina::geometry::pose::rigid_parts(&m, 1e-6).is_some(),
        "--hand-transform: a hand's placement must be rigid (a rotation and a translation, no scale or mirror; use --side left for a left hand)"
    );
    let placement = HandAnchor { transform: m, ..setup.anchor.clone() }.placement();
    let collision = SelfCollision::new(model);
    let shape = preshape::preshape(model, args.grasp, &collision)
        .ok_or_else(|| anyhow!("{}: the hand's skeleton has no palm to grasp with", args.hand))?;
    let start = posed_mesh(model, &placement, &shape.articulation);
    let inside = start.vertices.iter().filter(|v| surface.contains(v)).count();
    anyhow::ensure!(
        inside == 0,
        "--hand-transform puts {inside} of the pre-shaped hand's vertices inside the object; place the hand outside it (or leave --hand-transform out and let --from approach)"
    );
    let theta = dina::grasp::close_hand(model, &placement, surface, &shape.articulation, &setup.settings, &collision);
    Ok(measure(model, &placement, surface, theta, &collision))
}

/// A grasp no deeper in the object than the squeeze allows, and not through the hand itself:
/// otherwise no demo is written.
fn check_grasp(args: &GraspArgs, settings: &GraspSettings, result: &Grasp) -> anyhow::Result<()> {
    anyhow::ensure!(
        result.max_depth <= settings.squeeze + 2e-4,
        "the grasp ends {:.1} mm inside the object (the squeeze allows {:.1} mm); no demo written (try another --from, --fingers or --clearance-mm)",
        result.max_depth * 1e3,
        args.squeeze_mm
    );
    if let Some(c) = result.self_collisions.first() {
        bail!(
            "the grasp puts the {} {:.1} mm into the {} (the hand through itself); no demo written (try another --from, --fingers or --grasp)",
            c.a,
            c.depth * 1e3,
            c.b
        );
    }
    Ok(())
}

/// The demo file's comment, also the summary printed and recorded: the grasp, the command,
/// and its contact.
fn comment(args: &GraspArgs, result: &Grasp, volume_cm3: f64) -> String {
    let contact = result.contact_vertices;
    let touched: Vec<&str> = result.touching.iter().map(|f| f.name()).collect();
    let command: Vec<String> = std::env::args().skip(1).collect();
    format!(
        "A {} grasp authored by `dina grasp` (dina {}): {} on {}.\nMade with: dina {}\nFingers touching: {}; {contact} hand vertices within 2 mm; penetration {volume_cm3:.2} cm^3 (5 mm voxels), deepest {:.1} mm.",
        args.grasp.name(),
        env!("CARGO_PKG_VERSION"),
        args.hand,
        args.object,
        command.join(" "),
        if touched.is_empty() { "none".to_string() } else { touched.join(", ") },
        result.max_depth * 1e3,
    )
}

/// The demo file: the hand placed and posed as grasped (angles in degrees), on the object.
fn demo_text(
    args: &GraspArgs,
    model: &HandModel,
    result: &Grasp,
    side: Side,
    object_transform: &Matrix4<f64>,
    comment: &str,
) -> String {
    let mut placement = Matrix4::identity();
    placement.fixed_view_mut::<3, 3>(0, 0).copy_from(&result.placement.rotation);
    placement.fixed_view_mut::<3, 1>(0, 3).copy_from(&result.placement.translation);
    let out_dir = args.output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = |s: &str| inputs::name_in_file(s, out_dir);
    let pose: Vec<(String, f64)> = model
        .dofs
        .iter()
        .zip(&result.articulation)
        .filter(|(_, a)| a.abs() > 1e-9)
        .map(|(d, a)| (d.name.clone(), a.to_degrees()))
        .collect();
    hand_demo_toml(comment, &name(&args.hand), "", side, &placement, &pose, "", &name(&args.object), object_transform)
}

/// Sends the grasp to the recording and finishes it: the posed hand, the object, the hand
/// vertices within 2 mm of it, and the comment.
fn record(r: Recorder, posed: &Mesh, mesh: &Mesh, surface: &SurfaceDistance, comment: &str) -> anyhow::Result<()> {
    let near: Vec<_> = posed.vertices.iter().filter(|v| surface.closest(v).distance <= 0.002).copied().collect();
    r.send(Message::Clock(Clock::Static));
    r.send(mesh_message(paths::ANCHOR, posed, ANCHOR_COLOR));
    r.send(mesh_message(paths::SOURCE, mesh, SOURCE_COLOR));
    r.send(Message::Cameras(vec![(paths::WORLD, dina::recorder::scene::camera(&posed.vertices, &mesh.vertices))]));
    r.send(Message::Points {
        entity: paths::CONTACT.into(),
        positions: near.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect(),
        colors: vec![[230, 40, 40]],
        radius: 0.0015,
    });
    r.send(Message::Document {
        entity: paths::SUMMARY.into(),
        markdown: format!("# dina grasp\n{comment}\n\nRed: hand vertices within 2 mm of the object.\n"),
    });
    r.finish()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_of_any_magnitude_are_their_direction() {
        let unit = Vector3::new(1.0, 1.0, 0.0).normalize();
        for text in ["1,1,0", "1e200,1e200,0", "1e-200,1e-200,0", "1e-320,1e-320,0", "1.7e308,1.7e308,0"] {
            let d = direction("--from", text).unwrap().normalize();
            assert!((d - unit).norm() < 1e-12, "{text}: {d:?}");
        }
        assert_eq!(direction("--from", "2,1,0").unwrap(), Vector3::new(2.0, 1.0, 0.0));
        assert!(direction("--from", "0,0,0").is_err());
        assert!(direction("--from", "0,-0,0").is_err());
    }
}
