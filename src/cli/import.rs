//! `dina import hot3d`: a HOT3D sequence's frames as demos (see [`dina::capture`]). With
//! `--list`, what each hand touches in each frame; otherwise one frame's hand on one object,
//! written as a demo file.

use super::inputs::name_in_file;
use anyhow::{anyhow, bail, Context};
use clap::{Args, Subcommand, ValueEnum};
use dina::capture::contact::{touches, Touch};
use dina::capture::demo::{choose, demo_toml, CapturedHand, Choice};
use dina::capture::hot3d::{load_sequence, mano_pose, side_index, Frame, ObjectLibrary, Sequence, UmetrackPose};
use dina::distance::SurfaceDistance;
use dina::geometry::Matrix4;
use dina::hand::{HandModel, Side};
use dina::mesh::load::{load_mesh, DEFAULT_WELD_TOLERANCE};
use dina::outputs::{Files, Written};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct ImportArgs {
    #[command(subcommand)]
    what: ImportCommand,
}

#[derive(Subcommand, Debug)]
enum ImportCommand {
    /// A HOT3D sequence (Banerjee et al., CVPR 2025): the UmeTrack hand (or MANO) as captured.
    Hot3d(Hot3dArgs),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum HandModelKind {
    /// The sequence's own calibrated UmeTrack hand (`umetrack_hand_user_profile.json`).
    Umetrack,
    /// MANO, from the sequence's MANO parameters (needs the licensed MANO model files).
    Mano,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Limits {
    /// Each joint's limits widened to take in the captured angle, which is kept as captured.
    IncludePose,
    /// The model's limits; captured angles beyond them are clamped (and said).
    Model,
}

#[derive(Args, Debug)]
struct Hot3dArgs {
    /// The sequence folder (it holds umetrack_hand_pose_trajectory.jsonl).
    sequence: PathBuf,
    /// The object library folder (UID.glb meshes, instance.json).
    #[arg(long)]
    objects: PathBuf,
    /// Print, per frame and hand, the nearest object, its distance and the hand vertices within
    /// 2 mm of it, and write nothing.
    #[arg(long)]
    list: bool,
    /// The frame, by index (0 is the first; see --list). Default: where the hand touches an
    /// object most.
    #[arg(long, conflicts_with = "timestamp")]
    frame: Option<usize>,
    /// The frame, by its timestamp in nanoseconds.
    #[arg(long)]
    timestamp: Option<i64>,
    /// The hand: left or right. Default: the one in contact.
    #[arg(long)]
    hand: Option<String>,
    /// The object, by uid or name (instance.json). Default: the one the hand touches.
    #[arg(long)]
    object: Option<String>,
    /// The hand model of the demo.
    #[arg(long, value_enum, default_value = "umetrack")]
    hand_model: HandModelKind,
    /// With --hand-model mano: the folder holding MANO_RIGHT.pkl (and MANO_LEFT.pkl).
    #[arg(long)]
    mano_dir: Option<PathBuf>,
    /// The demo hand's joint limits.
    #[arg(long, value_enum, default_value = "include-pose")]
    joint_limits: Limits,
    /// The demo file to write.
    #[arg(short, long, required_unless_present = "list")]
    output: Option<PathBuf>,
    /// Also write the captured hand's 21 keypoints (its landmarks, OpenPose order, world
    /// coordinates) and the object as a keypoints/1 file, the input of `dina fit`.
    #[arg(long)]
    keypoints: Option<PathBuf>,
}

pub fn run(args: ImportArgs) -> anyhow::Result<()> {
    match args.what {
        ImportCommand::Hot3d(a) => hot3d(a),
    }
}

fn parse_side(s: &str) -> anyhow::Result<Side> {
    s.parse().map_err(|e| anyhow::anyhow!("--hand: {e}"))
}

/// The sequence's UmeTrack hand, left as defined and right mirrored.
fn hands(sequence: &Sequence) -> anyhow::Result<(HandModel, HandModel)> {
    let left = dina::hand::file::load_skinned_hand(&sequence.profile)?.model;
    let right = left.mirrored();
    Ok((left, right))
}

fn hot3d(args: Hot3dArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let sequence = load_sequence(&args.sequence)?;
    let library = ObjectLibrary::load(&args.objects)?;
    let side = args.hand.as_deref().map(parse_side).transpose()?;
    let uid = object_asked(&args, &library)?;
    let frame = frame_asked(&args, &sequence)?;
    if let Some(k) = frame {
        check_available(&sequence, k, side, uid.as_deref())?;
    }

    let (left, right) = hands(&sequence)?;
    let surfaces = surfaces(&sequence, &library, uid.as_deref())?;
    let all = touches(&sequence, &surfaces, &left, &right);

    if args.list {
        list(&sequence, &library, &all);
        return Ok(());
    }
    let output = args.output.as_deref().expect("clap requires --output without --list");
    let choice = choose(&all, frame, side, uid.as_deref())
        .ok_or_else(|| nothing_touches(frame, side, uid.as_deref(), &library))?;
    check_available(&sequence, choice.frame, Some(choice.side), Some(&choice.uid))?;
    let chosen = Chosen::new(&args, &sequence, &library, &all, choice, [&left, &right], output);

    let mut files = Files::default();
    files
        .input("the sequence's UmeTrack trajectory", &args.sequence.join("umetrack_hand_pose_trajectory.jsonl"))
        .input("the sequence's object poses", &args.sequence.join("dynamic_objects.csv"))
        .input("the sequence's hand profile", &sequence.profile)
        .input("the object's mesh", &chosen.mesh);
    let mut angles = chosen.pose.joint_angles.clone();
    let (beyond, comment_limits) = keep_in_limits(args.joint_limits, chosen.model, &mut angles);
    if chosen.pose.joint_angles[20..].iter().any(|a| *a != 0.0) {
        eprintln!("warning: frame {}: the wrist joints' angles are not zero; UmeTrack's skinning does not use them, nor does dina", chosen.choice.frame);
    }
    let mut comment = chosen.comment();
    let volume = chosen.penetration(&left, &right, &surfaces);
    if let Some(t) = chosen.touch {
        comment += &format!(
            "\nCaptured contact: {} hand vertices within 2 mm of the object, deepest {:.1} mm inside; penetration {:.2} cm^3 (5 mm voxels).",
            t.within,
            t.deepest * 1e3,
            volume * 1e6
        );
    }
    let widen = args.joint_limits == Limits::IncludePose && beyond.is_some();
    let text = match args.hand_model {
        HandModelKind::Umetrack => chosen.umetrack_demo(&mut files, angles, &(comment + &comment_limits), widen)?,
        HandModelKind::Mano => chosen.mano_demo(&mut files, &comment)?,
    };
    write_new(output, &text, "the demo file")?;
    if let Some(path) = &args.keypoints {
        chosen.write_keypoints(path)?;
    }
    chosen.report(volume, started);
    Ok(())
}

/// The object `--object` names, by uid, checked to have a mesh.
fn object_asked(args: &Hot3dArgs, library: &ObjectLibrary) -> anyhow::Result<Option<String>> {
    let uid = match &args.object {
        None => None,
        Some(key) => Some(library.resolve(key).ok_or_else(|| {
            let known: Vec<String> = library.names.iter().map(|(u, n)| format!("{n} ({u})")).collect();
            anyhow!(
                "--object {key}: {} names no such object; it knows {}",
                args.objects.join("instance.json").display(),
                known.join(", ")
            )
        })?),
    };
    if let Some(u) = &uid {
        if library.mesh(u).is_none() {
            bail!(
                "--object {}: {} has no mesh for {} ({u}.glb); choose an object with a mesh (dina import hot3d --list shows them)",
                args.object.as_deref().unwrap_or(u),
                args.objects.display(),
                library.name(u)
            );
        }
    }
    Ok(uid)
}

/// The frame `--frame` or `--timestamp` names, checked to be one of the sequence's.
fn frame_asked(args: &Hot3dArgs, sequence: &Sequence) -> anyhow::Result<Option<usize>> {
    Ok(match (args.frame, args.timestamp) {
        (Some(k), _) if k >= sequence.frames.len() => bail!(
            "--frame {k}: {} has {} frames (0 to {})",
            args.sequence.display(),
            sequence.frames.len(),
            sequence.frames.len() - 1
        ),
        (Some(k), _) => Some(k),
        (None, Some(ns)) => Some(sequence.frames.iter().position(|f| f.timestamp == ns).ok_or_else(|| {
            let nearest = sequence.frames.iter().enumerate().min_by_key(|(_, f)| (f.timestamp - ns).unsigned_abs());
            let (k, f) = nearest.expect("a sequence has frames");
            anyhow!(
                "--timestamp {ns}: no frame of {} has it; the nearest is frame {k} at {} ns (dina import hot3d --list shows them all)",
                args.sequence.display(),
                f.timestamp
            )
        })?),
        (None, None) => None,
    })
}

/// The surfaces of every object with a mesh that the sequence places, or only of the one
/// asked for, by uid.
fn surfaces(
    sequence: &Sequence,
    library: &ObjectLibrary,
    uid: Option<&str>,
) -> anyhow::Result<BTreeMap<String, SurfaceDistance>> {
    let mut surfaces = BTreeMap::new();
    let placed: std::collections::BTreeSet<&String> = sequence.frames.iter().flat_map(|f| f.objects.keys()).collect();
    for u in placed {
        if uid.is_some_and(|w| w != u.as_str()) {
            continue;
        }
        let Some(path) = library.mesh(u) else { continue };
        let loaded = load_mesh(&path, DEFAULT_WELD_TOLERANCE)?;
        surfaces.insert(u.clone(), SurfaceDistance::new(&loaded.mesh));
    }
    if surfaces.is_empty() && uid.is_none() {
        return Err(no_meshes(sequence, library));
    }
    Ok(surfaces)
}

/// The error when the library holds the mesh of none of the objects the sequence places: no
/// frame can touch anything, and it is the `--objects` folder (another sequence's library, or
/// a wrong folder) that is to be changed, not the frame, hand or object.
fn no_meshes(sequence: &Sequence, library: &ObjectLibrary) -> anyhow::Error {
    let placed: std::collections::BTreeSet<&String> = sequence.frames.iter().flat_map(|f| f.objects.keys()).collect();
    if placed.is_empty() {
        return anyhow!(
            "{}: its dynamic_objects.csv places no object: there is nothing for a hand to touch; give a sequence with objects",
            sequence.dir.display()
        );
    }
    let wanted: Vec<String> = placed
        .iter()
        .map(|u| match library.name(u) {
            name if name == **u => format!("{u}.glb"),
            name => format!("{name} ({u}.glb)"),
        })
        .collect();
    anyhow!(
        "--objects {}: holds the mesh of none of the objects the sequence places: {}; give the object library of this sequence's HOT3D release (UID.glb files and instance.json)",
        library.dir.display(),
        wanted.join(", ")
    )
}

/// The error when no frame matches what the user fixed: it says what was fixed.
fn nothing_touches(
    frame: Option<usize>,
    side: Option<Side>,
    uid: Option<&str>,
    library: &ObjectLibrary,
) -> anyhow::Error {
    anyhow!(
        "no frame{} where {} touches {}: choose with --frame, --hand and --object (dina import hot3d --list shows what touches what)",
        frame.map(|k| format!(" {k}")).unwrap_or_default(),
        side.map(|s| format!("the {} hand", s)).unwrap_or("a hand".into()),
        uid.map(|u| library.name(u)).unwrap_or("an object with a mesh".into())
    )
}

/// How far the captured angles pass the model's limits, and the demo comment's line on it.
/// With `--joint-limits model` the angles are clamped into the limits, with a warning.
fn keep_in_limits(limits: Limits, model: &HandModel, angles: &mut [f64]) -> (Option<(usize, f64)>, String) {
    let beyond = limits_passed(model, angles);
    let comment = match (limits, beyond) {
        (_, None) => String::new(),
        (Limits::IncludePose, Some((n, worst))) => format!(
            "\n{n} captured joint angles pass the model's limits (by up to {:.1} degrees): the limits are widened to take them in.",
            worst.to_degrees()
        ),
        (Limits::Model, Some((n, worst))) => {
            for (a, d) in angles.iter_mut().zip(&model.dofs) {
                *a = a.clamp(d.lower, d.upper);
            }
            eprintln!(
                "warning: {n} captured joint angles pass the model's limits (by up to {:.1} degrees); clamped into them (--joint-limits include-pose keeps them)",
                worst.to_degrees()
            );
            format!("\n{n} captured joint angles were clamped into the model's limits (by up to {:.1} degrees).", worst.to_degrees())
        }
    };
    (beyond, comment)
}

/// The frame, hand and object chosen, and what the demo is made of: what every step of the
/// import after the choice reads.
struct Chosen<'a> {
    args: &'a Hot3dArgs,
    sequence: &'a Sequence,
    library: &'a ObjectLibrary,
    choice: Choice,
    frame: &'a Frame,
    /// What the chosen hand touches of the chosen object in that frame, if it touches it.
    touch: Option<&'a Touch>,
    /// The object's mesh file.
    mesh: PathBuf,
    /// The hand's pose as captured.
    pose: &'a UmetrackPose,
    /// The sequence's UmeTrack hand of the chosen side.
    model: &'a HandModel,
    output: &'a Path,
    /// The demo file's folder, which the paths written in it are relative to.
    out_dir: &'a Path,
}

impl<'a> Chosen<'a> {
    /// `hands` is the sequence's UmeTrack hand, left and right.
    fn new(
        args: &'a Hot3dArgs,
        sequence: &'a Sequence,
        library: &'a ObjectLibrary,
        all: &'a [Touch],
        choice: Choice,
        hands: [&'a HandModel; 2],
        output: &'a Path,
    ) -> Self {
        let frame = &sequence.frames[choice.frame];
        let touch = all.iter().find(|t| t.frame == choice.frame && t.side == choice.side && t.uid == choice.uid);
        let mesh = library.mesh(&choice.uid).expect("chosen among objects with meshes");
        let pose = frame.hands[side_index(choice.side)].as_ref().expect("available");
        let out_dir = output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let model = if choice.side == Side::Left { hands[0] } else { hands[1] };
        Chosen { args, sequence, library, choice, frame, touch, mesh, pose, model, output, out_dir }
    }

    /// The object's world transform in the chosen frame.
    fn object_pose(&self) -> &'a Matrix4<f64> {
        &self.frame.objects[&self.choice.uid]
    }

    /// The demo comment's opening: what was imported, and the command that did it.
    fn comment(&self) -> String {
        let command: Vec<String> = std::env::args().skip(1).collect();
        format!(
            "HOT3D frame {} ({} ns) of {}: the {} hand on {} ({}), imported by dina {}.\nMade with: dina {}",
            self.choice.frame,
            self.frame.timestamp,
            self.args.sequence.display(),
            self.choice.side,
            self.library.name(&self.choice.uid),
            self.choice.uid,
            env!("CARGO_PKG_VERSION"),
            command.join(" ")
        )
    }

    /// The capture's own penetration (m^3), measured as the paper's V is (5 mm voxels).
    fn penetration(&self, left: &HandModel, right: &HandModel, surfaces: &BTreeMap<String, SurfaceDistance>) -> f64 {
        let hand = dina::capture::contact::posed_hand(left, right, self.choice.side, self.pose);
        let world = dina::mesh::Mesh::new(hand, self.model.rest.triangles.clone());
        let object = surfaces[&self.choice.uid].mesh().transformed(self.object_pose());
        dina::metrics::penetration_volume(
            &SurfaceDistance::new(&object),
            &SurfaceDistance::new(&world),
            dina::metrics::PENETRATION_VOXEL,
        )
    }

    /// The demo text with the UmeTrack hand, posed at `angles`, once the files are checked.
    fn umetrack_demo(&self, files: &mut Files, angles: Vec<f64>, comment: &str, widen: bool) -> anyhow::Result<String> {
        files
            .output("--output", Some(self.output), Written::Demo)
            .output("--keypoints", self.args.keypoints.as_deref(), Written::Json)
            .check()?;
        let names: Vec<String> = self.model.dofs.iter().map(|d| d.name.clone()).collect();
        let captured = UmetrackPose { wrist: self.pose.wrist, joint_angles: angles };
        let profile = name_in_file(&self.sequence.profile.display().to_string(), self.out_dir);
        let hand = CapturedHand::Umetrack { profile: &profile, pose: &captured, dof_names: &names };
        Ok(demo_toml(comment, &hand, self.choice.side, &self.object_name(), self.object_pose(), widen))
    }

    /// The demo text with the MANO hand of the frame's MANO parameters, once the files are
    /// checked.
    fn mano_demo(&self, files: &mut Files, comment: &str) -> anyhow::Result<String> {
        let dir = self
            .args
            .mano_dir
            .as_deref()
            .ok_or_else(|| anyhow!("--hand-model mano needs --mano-dir DIR (the folder holding MANO_RIGHT.pkl)"))?;
        if self.choice.side == Side::Left {
            bail!("--hand-model mano: the left hand needs smplx's fix of MANO_LEFT.pkl's shape directions, which dina does not apply; import the left hand with --hand-model umetrack");
        }
        let model_path = dir.join("MANO_RIGHT.pkl");
        if !model_path.is_file() {
            bail!("{}: no such file; --mano-dir is the folder holding MANO_RIGHT.pkl", model_path.display());
        }
        let mano = mano_pose(&self.args.sequence, self.frame.timestamp, self.choice.side)?;
        files
            .input("the sequence's MANO trajectory", &self.args.sequence.join("mano_hand_pose_trajectory.jsonl"))
            .input("the MANO model", &model_path)
            .output("--output", Some(self.output), Written::Demo)
            .output("--keypoints", self.args.keypoints.as_deref(), Written::Json)
            .check()?;
        let model = name_in_file(&model_path.display().to_string(), self.out_dir);
        let hand = CapturedHand::Mano { model: &model, pose: &mano };
        Ok(demo_toml(
            comment,
            &hand,
            self.choice.side,
            &self.object_name(),
            self.object_pose(),
            self.args.joint_limits == Limits::IncludePose,
        ))
    }

    /// The object's mesh as the demo file names it.
    fn object_name(&self) -> String {
        name_in_file(&self.mesh.display().to_string(), self.out_dir)
    }

    /// Writes the keypoints/1 file at `path`: the landmarks of the hand as captured (the
    /// UmeTrack hand, whichever model the demo uses) and the object.
    fn write_keypoints(&self, path: &Path) -> anyhow::Result<()> {
        use dina::hand::keypoints::{keypoints, tip_vertices, KeypointOrder};
        let (model, pose) = (self.model, self.pose);
        let local = keypoints(model, &pose.joint_angles[..model.dofs.len()], &tip_vertices(model));
        let world = local.map(|p| nalgebra::Point3::from((pose.wrist * p.to_homogeneous()).xyz()));
        let mut doc = dina::demo::keypoints::keypoints_json(&world, KeypointOrder::Openpose, self.choice.side);
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let t = self.object_pose();
        let rows: Vec<Vec<f64>> = (0..4).map(|r| (0..4).map(|c| t[(r, c)]).collect()).collect();
        doc["object"] =
            serde_json::json!({ "mesh": name_in_file(&self.mesh.display().to_string(), dir), "transform": rows });
        write_new(path, &serde_json::to_string_pretty(&doc)?, "the keypoints")?;
        say!("keypoints: {}", path.display());
        Ok(())
    }

    /// The summary once the demo is written; `volume` is the captured penetration (m^3).
    fn report(&self, volume: f64, started: Instant) {
        say!(
            "frame {} ({} ns): the {} hand on {} ({}){}",
            self.choice.frame,
            self.frame.timestamp,
            self.choice.side,
            self.library.name(&self.choice.uid),
            self.choice.uid,
            self.touch.map(|t| format!(", {} hand vertices within 2 mm", t.within)).unwrap_or_default()
        );
        say!("captured penetration: {:.2} cm^3 (5 mm voxels)", volume * 1e6);
        say!("demo: {} ({:.0} ms)", self.output.display(), started.elapsed().as_secs_f64() * 1e3);
    }
}

/// Whether frame `k` has the hand's and the object's poses, per the masks and the files.
fn check_available(sequence: &Sequence, k: usize, side: Option<Side>, uid: Option<&str>) -> anyhow::Result<()> {
    let f = &sequence.frames[k];
    let dir = sequence.dir.display();
    if !f.hand_pose_available {
        bail!("frame {k} ({} ns): {dir}/masks/mask_hand_pose_available.csv says the hand poses are not available there; choose another frame (dina import hot3d --list)", f.timestamp);
    }
    if !f.object_pose_available {
        bail!("frame {k} ({} ns): {dir}/masks/mask_object_pose_available.csv says the object poses are not available there; choose another frame (dina import hot3d --list)", f.timestamp);
    }
    if let Some(s) = side {
        if f.hands[side_index(s)].is_none() {
            bail!("frame {k} ({} ns): the {} hand has no pose in {dir}/umetrack_hand_pose_trajectory.jsonl; choose another frame or hand", f.timestamp, s);
        }
    }
    if let Some(u) = uid {
        if !f.objects.contains_key(u) {
            bail!("frame {k} ({} ns): object {u} has no pose in {dir}/dynamic_objects.csv; choose another frame or object", f.timestamp);
        }
    }
    Ok(())
}

/// How many of `angles` pass the model's limits, and by how much at most (radians).
fn limits_passed(model: &HandModel, angles: &[f64]) -> Option<(usize, f64)> {
    let over: Vec<f64> =
        model.dofs.iter().zip(angles).map(|(d, a)| (d.lower - a).max(a - d.upper)).filter(|x| *x > 1e-9).collect();
    (!over.is_empty()).then(|| (over.len(), over.iter().copied().fold(0.0, f64::max)))
}

/// Writes a new file through a temporary one, so a failed write leaves nothing half-written.
fn write_new(path: &Path, text: &str, what: &str) -> anyhow::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, text).with_context(|| format!("{}: cannot write {what}", path.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write {what}", path.display()))?;
    Ok(())
}

/// The `--list` table: per frame and hand, its nearest object.
fn list(sequence: &Sequence, library: &ObjectLibrary, all: &[Touch]) {
    say!("frame  timestamp_ns        hand   nearest object            distance_mm  within_2mm  deepest_mm");
    for (k, f) in sequence.frames.iter().enumerate() {
        for side in [Side::Left, Side::Right] {
            let row = if !f.hand_pose_available || !f.object_pose_available {
                "(pose not available: masks)".to_string()
            } else if f.hands[side_index(side)].is_none() {
                "(no pose of this hand)".to_string()
            } else {
                match all
                    .iter()
                    .filter(|t| t.frame == k && t.side == side)
                    .min_by(|a, b| b.within.cmp(&a.within).then(a.nearest.total_cmp(&b.nearest)))
                {
                    Some(t) => format!(
                        "{:<25} {:>11.1} {:>11} {:>11.1}",
                        format!("{} ({})", library.name(&t.uid), t.uid),
                        t.nearest * 1e3,
                        t.within,
                        t.deepest * 1e3
                    ),
                    None => "(no object with a mesh)".to_string(),
                }
            };
            say!("{k:>5}  {:<18}  {:<5}  {row}", f.timestamp, side);
        }
    }
    let missing: Vec<String> = sequence
        .frames
        .iter()
        .flat_map(|f| f.objects.keys())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .filter(|u| library.mesh(u).is_none())
        .map(|u| format!("{} ({u})", library.name(u)))
        .collect();
    if !missing.is_empty() {
        say!("objects placed in the sequence but without a mesh in {}: {}", library.dir.display(), missing.join(", "));
    }
}
