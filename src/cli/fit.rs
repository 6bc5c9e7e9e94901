//! `dina fit`: a hand demo from 21 captured keypoints (a `keypoints/1` file): any of our hands
//! fitted to them by least squares ([`dina::hand::fit`]), its contact and penetration with the
//! object measured, and the demo file written.

use super::inputs;
use anyhow::{anyhow, bail, Context};
use clap::{Args, ValueEnum};
use dina::demo::keypoints::Keypoints;
use dina::demo::{hand_demo_toml, HandSource, MeshSource};
use dina::distance::SurfaceDistance;
use dina::geometry::Matrix4;
use dina::geometry::Point3;
use dina::hand::fit::{bone_ratios, fit, flatness_ratio, likely_mistake, normalise_bones, Fit, SUSPECT_ERROR};
use dina::hand::keypoints::tip_vertices;
use dina::hand::kinematics::posed_mesh;
use dina::hand::HandModel;
use dina::hand::Side;
use dina::mesh::load::DEFAULT_WELD_TOLERANCE;
use dina::mesh::Mesh;
use dina::outputs::{Files, Written};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Normalise {
    /// When some bone of the capture is more than 5 % longer or shorter than the model's.
    Auto,
    Always,
    Never,
}

#[derive(Args, Debug)]
pub struct FitArgs {
    /// The hand: `builtin`, a hand .json file (skinned-hand/1 or an UmeTrack model), or a MANO model (.pkl).
    #[arg(long, default_value = "builtin")]
    hand: String,
    /// Which hand, when the keypoints file does not say: right, or left (a right model is mirrored).
    #[arg(long)]
    side: Option<String>,
    /// A MANO hand's shape: up to 10 comma-separated betas.
    #[arg(long, allow_hyphen_values = true)]
    betas: Option<String>,
    /// A MANO hand's PCA pose space size (1 to 45) [default: 15].
    #[arg(long)]
    pca_components: Option<usize>,
    /// The keypoints: a keypoints/1 JSON file.
    #[arg(long)]
    keypoints: PathBuf,
    /// The object held (the demo's source): a mesh file or builtin:NAME; default: the
    /// keypoints file's object.
    #[arg(long)]
    object: Option<String>,
    /// The object's world transform: 16 numbers, row-major, or a file holding them.
    #[arg(long, allow_hyphen_values = true)]
    object_transform: Option<String>,
    /// Normalise the capture's bone lengths to the model's before fitting.
    #[arg(long, value_enum, default_value = "auto")]
    normalise: Normalise,
    /// The demo file to write.
    #[arg(long, short)]
    output: PathBuf,
}

/// Bones more than this far from the model's length (as a ratio) call for normalisation.
const PROPORTION_TOLERANCE: f64 = 0.05;
/// A fitted hand this far inside the object (m^3) is misplaced, not grasping.
const SUSPECT_PENETRATION: f64 = 10e-6;
/// Keypoints whose spread across their main axis is under this fraction of the spread along it
/// lie on a line: no hand's do.
const LINE_RATIO: f64 = 0.05;

/// The fitted hand's keypoints, world coordinates (`mano` order).
fn posed_keypoints(model: &HandModel, fitted: &Fit, tips: &[usize; 5]) -> [Point3<f64>; 21] {
    dina::hand::keypoints::keypoints(model, &fitted.articulation, tips).map(|k| fitted.placement.apply(&k))
}

/// What looks wrong with a capture, from its keypoints and the mean error its fit reached
/// (metres): on a line, or a fit above [`SUSPECT_ERROR`], with the likeliest mistake when
/// undoing one fits much better.
fn suspicions(
    model: &HandModel,
    tips: &[usize; 5],
    keypoints: &Keypoints,
    error: f64,
    prepare: &dina::hand::fit::Prepare<'_>,
) -> Vec<String> {
    let mut out = Vec::new();
    let ratio = flatness_ratio(&keypoints.mano_order);
    if ratio < LINE_RATIO {
        out.push(format!(
            "the keypoints lie nearly on a line (their spread across it is {:.1} % of their spread along it): a hand's do not; check that each keypoint is one [x, y, z] of the capture",
            ratio * 100.0
        ));
    }
    if error > SUSPECT_ERROR {
        let cause = match likely_mistake(model, tips, &keypoints.mano_order, keypoints.order, error, prepare) {
            Some((mistake, e)) => format!("{mistake} (mean {:.1} mm)", e * 1e3),
            None => "check the side, the joint order (\"order\") and the units".into(),
        };
        out.push(format!(
            "the fit is {:.1} mm off on average (above {:.0} mm): the keypoints are not this hand's as read; {cause}",
            error * 1e3,
            SUSPECT_ERROR * 1e3
        ));
    }
    out
}

pub fn run(args: FitArgs) -> anyhow::Result<()> {
    let given = Given::read(&args)?;
    let (model, keypoints) = (&given.model, &given.keypoints);
    let tips = tip_vertices(model);
    let (fitted, normalise) = fit_keypoints(model, &tips, keypoints, args.normalise);
    let posed = posed_mesh(model, &fitted.placement, &fitted.articulation);
    let surface = SurfaceDistance::new(&given.mesh);
    let (touching, volume) = contact(model, &fitted, &surface, &posed, &given.object_name);
    let prepare = |t: &[Point3<f64>; 21]| if normalise { normalise_bones(model, &tips, t) } else { *t };
    for w in suspicions(model, &tips, keypoints, fitted.mean_error(), &prepare) {
        eprintln!("warning: {}: {w}", args.keypoints.display());
    }
    if volume > SUSPECT_PENETRATION {
        let palm = dina::hand::fit::palm_centre(&posed_keypoints(model, &fitted, &tips));
        let inside = if surface.contains(&palm) { " with its palm inside the object" } else { "" };
        eprintln!(
            "warning: the fitted hand is {:.1} cm^3 inside {}{inside} (above {:.0} cm^3, which a grasp's soft contact does not reach): check the object's transform against the keypoints' frame (the same origin, the same units)",
            volume * 1e6,
            given.object_name,
            SUSPECT_PENETRATION * 1e6
        );
    }

    let out_dir = args.output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let text = hand_demo_toml(
        &comment(&args, keypoints, &fitted, normalise, touching, volume),
        &inputs::name_in_file(&args.hand, out_dir),
        &given.anchor_lines,
        given.side,
        &placement_matrix(&fitted),
        &pose_by_name(model, &fitted),
        "",
        &inputs::name_in_file(&given.object_mesh.name(), out_dir),
        &given.object_transform,
    );
    std::fs::write(&args.output, text)
        .with_context(|| format!("{}: cannot write the demo file", args.output.display()))?;
    say!("demo: {}", args.output.display());
    Ok(())
}

/// What `dina fit` works from, read from the flags and the keypoints file and checked once,
/// with their warnings printed, before any fitting.
struct Given {
    keypoints: Keypoints,
    side: Side,
    model: HandModel,
    /// The lines a MANO hand's `[anchor]` needs beside its path (its betas and PCA size).
    anchor_lines: String,
    /// The object as the flags or the keypoints file name it, for messages.
    object_name: String,
    object_mesh: MeshSource,
    object_transform: Matrix4<f64>,
    mesh: Mesh,
}

impl Given {
    fn read(args: &FitArgs) -> anyhow::Result<Self> {
        let keypoints = Keypoints::load(&args.keypoints).map_err(|e| anyhow!(e))?;
        for w in &keypoints.warnings {
            eprintln!("warning: {}: {w}", args.keypoints.display());
        }
        let side = side(args, &keypoints)?;
        let (hand, anchor_lines) = hand_source(args)?;
        // Another hand has neither: the flags would be ignored, and the fit not be what was asked.
        if !matches!(hand, HandSource::Mano { .. }) {
            if args.betas.is_some() {
                bail!("--betas: only for a MANO (.pkl) hand");
            }
            if let Some(n) = args.pca_components {
                bail!("--pca-components {n}: only for a MANO (.pkl) hand (--hand {} has joint angles)", args.hand);
            }
        }
        let (anchor, model) = super::inputs::hand_at_rest(hand, side, &args.hand)?;
        let (object_name, object_mesh, object_transform) = object(args, &keypoints)?;
        let source = dina::demo::Object { mesh: object_mesh.clone(), transform: object_transform };
        let mut files = Files::default();
        files
            .input("--keypoints", &args.keypoints)
            .hand("--hand", &anchor.hand)
            .object(if args.object.is_some() { "--object" } else { "the object the keypoints file names" }, &source)
            .transform("--object-transform", args.object_transform.as_deref())
            .output("--output", Some(&args.output), Written::Demo)
            .check()?;
        let (mesh, mesh_warnings) = source.mesh(DEFAULT_WELD_TOLERANCE)?;
        for w in mesh_warnings {
            eprintln!("warning: {object_name}: {w}");
        }
        Ok(Given { keypoints, side, model, anchor_lines, object_name, object_mesh, object_transform, mesh })
    }
}

/// The side: the keypoints file's, else `--side`, else right; the two must agree.
fn side(args: &FitArgs, keypoints: &Keypoints) -> anyhow::Result<Side> {
    let given: Option<Side> = args.side.as_deref().map(str::parse).transpose().map_err(|e| anyhow!("--side: {e}"))?;
    Ok(match (keypoints.side, given) {
        (Some(s), None) => s,
        (None, None) => Side::Right,
        (None, Some(given)) => given,
        (Some(s), Some(given)) if given == s => s,
        (Some(_), Some(given)) => {
            bail!("--side {given}: the keypoints file {} says the other side", args.keypoints.display())
        }
    })
}

/// The hand `--hand` names, and the `[anchor]` lines a MANO hand's `--betas` and
/// `--pca-components` become.
fn hand_source(args: &FitArgs) -> anyhow::Result<(HandSource, String)> {
    Ok(match args.hand.as_str() {
        "builtin" => (HandSource::Builtin, String::new()),
        p if p.ends_with(".json") => (HandSource::Skinned(PathBuf::from(p)), String::new()),
        p if p.ends_with(".pkl") => {
            let betas = match &args.betas {
                None => Vec::new(),
                Some(text) => text
                    .split(',')
                    .map(|w| w.trim().parse::<f64>())
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|_| anyhow!("--betas '{text}': comma-separated numbers"))?,
            };
            anyhow::ensure!(
                betas.len() <= 10 && betas.iter().all(|b| b.is_finite()),
                "--betas: at most 10 finite numbers (MANO's shape)"
            );
            let components = args.pca_components.unwrap_or(dina::hand::mano::DEFAULT_COMPONENTS);
            anyhow::ensure!((1..=45).contains(&components), "--pca-components {components}: MANO has 1 to 45");
            let lines = format!(
                "betas = [{}]\npca_components = {}\n",
                betas.iter().map(|b| format!("{b}")).collect::<Vec<_>>().join(", "),
                components
            );
            let source = HandSource::Mano { path: PathBuf::from(p), betas, components, space: Default::default() };
            (source, lines)
        }
        p => bail!("--hand: '{p}' is neither builtin, a hand .json file (skinned-hand/1 or UmeTrack) nor a MANO .pkl"),
    })
}

/// The object held: the flag, else the keypoints file's; its name, mesh and transform.
fn object(args: &FitArgs, keypoints: &Keypoints) -> anyhow::Result<(String, MeshSource, Matrix4<f64>)> {
    Ok(match (&args.object, &keypoints.object) {
        (Some(o), _) => {
            let m = inputs::transform("--object-transform", args.object_transform.as_deref())?;
            (o.clone(), MeshSource::parse(o, Path::new("")).map_err(|e| anyhow!("--object: {e}"))?, m)
        }
        (None, Some((mesh, m))) => {
            anyhow::ensure!(
                args.object_transform.is_none(),
                "--object-transform without --object: the keypoints file gives the object's transform"
            );
            (mesh.name(), mesh.clone(), *m)
        }
        (None, None) => bail!(
            "no object: give --object MESH, or an \"object\" in {} (the demo needs the object the hand holds)",
            args.keypoints.display()
        ),
    })
}

/// The hand fitted to the keypoints, their bones first normalised to the model's when
/// `normalise` asks (or, with `auto`, when they differ); says the fit's error. Also whether
/// they were normalised.
fn fit_keypoints(model: &HandModel, tips: &[usize; 5], keypoints: &Keypoints, normalise: Normalise) -> (Fit, bool) {
    let ratios = bone_ratios(model, tips, &keypoints.mano_order);
    let (lo, hi) = ratios.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &r| (l.min(r), h.max(r)));
    let differ = ratios.iter().any(|r| (r - 1.0).abs() > PROPORTION_TOLERANCE);
    let normalise = match normalise {
        Normalise::Auto => differ,
        Normalise::Always => true,
        Normalise::Never => false,
    };
    let targets = if normalise { normalise_bones(model, tips, &keypoints.mano_order) } else { keypoints.mano_order };
    if normalise {
        say!(
            "bone lengths: the capture's are {:.0} % to {:.0} % of the model's; normalised to the model's",
            lo * 100.0,
            hi * 100.0
        );
    }
    let fitted = fit(model, tips, &targets);
    say!("fit error: mean {:.2} mm, max {:.2} mm", fitted.mean_error() * 1e3, fitted.max_error() * 1e3);
    if normalise {
        let raw: Vec<f64> = {
            let k = posed_keypoints(model, &fitted, tips);
            (0..21).map(|i| (k[i] - keypoints.mano_order[i]).norm()).collect()
        };
        say!(
            "  against the keypoints as captured (before normalisation): mean {:.2} mm, max {:.2} mm",
            raw.iter().sum::<f64>() / 21.0 * 1e3,
            raw.iter().copied().fold(0.0, f64::max) * 1e3
        );
    }
    (fitted, normalise)
}

/// What the fitted hand (`posed`) touches and how deep it goes, measured as `dina grasp`
/// measures it, and said: the hand vertices within 2 mm, and the penetration volume (m^3).
fn contact(
    model: &HandModel,
    fitted: &Fit,
    surface: &SurfaceDistance,
    posed: &Mesh,
    object_name: &str,
) -> (usize, f64) {
    let check = dina::hand::collision::SelfCollision::new(model);
    let measured = dina::grasp::measure(model, &fitted.placement, surface, fitted.articulation.clone(), &check);
    let (touching, deepest) = (measured.contact_vertices, measured.max_depth);
    let volume =
        dina::metrics::penetration_volume(surface, &SurfaceDistance::new(posed), dina::metrics::PENETRATION_VOXEL);
    say!(
        "contact: {touching} hand vertices within 2 mm; penetration {:.2} cm^3 (5 mm voxels), deepest {:.1} mm",
        volume * 1e6,
        deepest * 1e3
    );
    if touching == 0 {
        eprintln!("warning: the fitted hand does not touch {object_name}; check the object's transform against the keypoints' frame");
    }
    (touching, volume)
}

/// The fitted placement as a 4x4 matrix.
fn placement_matrix(fitted: &Fit) -> Matrix4<f64> {
    let mut placement = Matrix4::identity();
    placement.fixed_view_mut::<3, 3>(0, 0).copy_from(&fitted.placement.rotation);
    placement.fixed_view_mut::<3, 1>(0, 3).copy_from(&fitted.placement.translation);
    placement
}

/// The fitted articulation as the demo's `pose`: the dofs away from zero, angles in degrees.
fn pose_by_name(model: &HandModel, fitted: &Fit) -> Vec<(String, f64)> {
    model
        .dofs
        .iter()
        .zip(&fitted.articulation)
        .filter(|(_, a)| a.abs() > 1e-12)
        .map(|(d, a)| (d.name.clone(), if d.angular { a.to_degrees() } else { *a }))
        .collect()
}

/// The demo file's comment: what was fitted to what, the command, and how well.
fn comment(
    args: &FitArgs,
    keypoints: &Keypoints,
    fitted: &Fit,
    normalise: bool,
    touching: usize,
    volume: f64,
) -> String {
    let command: Vec<String> = std::env::args().skip(1).collect();
    format!(
        "A hand fitted to captured keypoints by `dina fit` (dina {}): {} to {} ({} order).\nMade with: dina {}\nFit error: mean {:.2} mm, max {:.2} mm{}; {touching} hand vertices within 2 mm of the object, penetration {:.2} cm^3.",
        env!("CARGO_PKG_VERSION"),
        args.hand,
        args.keypoints.display(),
        keypoints.order.name(),
        command.join(" "),
        fitted.mean_error() * 1e3,
        fitted.max_error() * 1e3,
        if normalise { " (bones normalised)" } else { "" },
        volume * 1e6,
    )
}
