//! MANO model files (`MANO_RIGHT.pkl`, `MANO_LEFT.pkl`, as the MANO authors distribute them): a
//! Python 2 pickle of a dict holding numpy arrays, chumpy `Ch` objects (`shapedirs`) and a scipy
//! sparse `J_regressor`, read here with no Python ([`super::pickle`]).
//!
//! The MANO formulas (Romero et al. 2017), with 778 vertices and 16 joints:
//! - shape: v_shaped = v_template + shapedirs . betas; joints J = J_regressor . v_shaped;
//! - pose: 16 axis-angle rotations (the wrist's is the global one; dina keeps it at zero and
//!   moves the hand rigidly instead); the 15 finger joints' 45 values are
//!   hands_mean + sum_k c_k hands_components[k] in the PCA pose space;
//! - pose blend shapes: v_posed = v_shaped + posedirs . [R_1 - I, ..., R_15 - I] (flattened);
//! - skinning: G_j = G_parent [R_j | J_j - J_parent], and v = sum_j w_j (G_j - G_j [J_j; 0]) v_posed.
//!
//! The wrist opening is closed as ContactOpt does, so the mesh is watertight: a vertex at the
//! centre of the boundary loop (its template, blend shapes and weights the loop's mean) and a
//! fan of triangles.

use super::mano_rig::ManoRig;
use super::pickle::{parse, PickleError, Value};
use super::Side;

pub use super::mano_rig::{DEFAULT_COMPONENTS, PCA_LIMIT};
use std::path::Path;

/// An n-dimensional array of f64 (row-major).
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

/// A MANO model as read from its file (wrist closed).
#[derive(Clone, Debug)]
pub struct ManoModel {
    pub side: Side,
    /// 778 (+1 closing) vertices.
    pub v_template: Vec<[f64; 3]>,
    pub faces: Vec<[u32; 3]>,
    /// [vertex][coordinate][beta], 10 betas.
    pub shapedirs: Vec<f64>,
    pub betas: usize,
    /// [vertex][coordinate][135].
    pub posedirs: Vec<f64>,
    /// Per joint: (vertex, weight) of the joint regressor.
    pub j_regressor: Vec<Vec<(usize, f64)>>,
    /// [vertex][16].
    pub weights: Vec<[f64; 16]>,
    pub parents: [Option<usize>; 16],
    /// 45 x 45: row k is the k-th principal component of the 45 finger pose values.
    pub hands_components: Vec<Vec<f64>>,
    pub hands_mean: Vec<f64>,
}

/// An entry of a MANO file that is not the array or sparse matrix it should be.
#[derive(Debug, thiserror::Error)]
#[error("{what}: {problem}")]
pub struct ArrayError {
    /// The entry's key.
    pub what: &'static str,
    pub problem: ArrayProblem,
}

#[derive(Debug, thiserror::Error)]
pub enum ArrayProblem {
    #[error("an empty chumpy object")]
    EmptyChumpy,
    #[error("a chumpy object without 'x'")]
    ChumpyWithoutX,
    #[error("a {0}, not a numpy array")]
    OtherClass(String),
    #[error("not a numpy array")]
    NotAnArray,
    #[error("an array without data")]
    NoData,
    #[error("unexpected array state")]
    UnexpectedState,
    #[error("no shape")]
    NoShape,
    #[error("no dtype")]
    NoDtype,
    #[error("big-endian arrays are not supported")]
    BigEndian,
    #[error("array data is not raw bytes")]
    NotBytes,
    #[error("arrays of '{0}' are not supported")]
    UnsupportedKind(String),
    #[error("{bytes} bytes of data for shape {shape:?}")]
    SizeMismatch { bytes: usize, shape: Vec<usize> },
    #[error("not a sparse matrix")]
    NotSparse,
    #[error("a {class} without '{key}'")]
    SparseWithout { class: String, key: &'static str },
    #[error("bad shape")]
    BadShape,
    #[error("inconsistent sparse arrays")]
    Inconsistent,
    #[error("index out of range")]
    OutOfRange,
}

/// Why a MANO model file could not be used. Wrapped errors' texts are part of the messages, so they are not also
/// their `source()`: the command line prints an error's sources after it.
#[derive(Debug, thiserror::Error)]
pub enum ManoError {
    #[error("cannot read the file ({0})")]
    Unreadable(std::io::Error),
    #[error("not a Python pickle ({0}); a MANO model is a .pkl file from the MANO website")]
    NotPickle(PickleError),
    #[error("not a MANO model: the pickle does not hold a dict")]
    NotDict,
    #[error("not a MANO model: no '{0}' entry")]
    Missing(&'static str),
    #[error(transparent)]
    Array(#[from] ArrayError),
    #[error("not a MANO model: {what} has shape {shape:?}")]
    Shape { what: &'static str, shape: Vec<usize> },
    #[error("not a MANO model: posedirs {posedirs:?}, weights {weights:?}, kintree_table {kintree:?} (expected [{nv}, 3, 135], [{nv}, 16], [2, 16])")]
    Shapes { posedirs: Vec<usize>, weights: Vec<usize>, kintree: Vec<usize>, nv: usize },
    #[error("not a MANO model: hands_components must be 45 x 45, hands_mean 45, J_regressor 16 rows")]
    PcaShapes,
    #[error("not a MANO model: kintree_table is not a tree in joint order")]
    NotATree,
    #[error("kintree_table differs from MANO's joint order")]
    JointOrder,
    #[error("not a MANO model: a face refers to a missing vertex")]
    MissingVertex,
}

fn array(v: &Value, what: &'static str) -> Result<Array, ArrayError> {
    let fail = |problem| ArrayError { what, problem };
    match v.class_name().as_deref() {
        Some("chumpy.ch.Ch") | Some("chumpy.Ch") => {
            // A chumpy value keeps its array in the state's `x`.
            let Value::Object { state: Some(state), .. } = v else {
                return Err(fail(ArrayProblem::EmptyChumpy));
            };
            return array(state.get("x").ok_or_else(|| fail(ArrayProblem::ChumpyWithoutX))?, what);
        }
        Some(c) if c.ends_with("multiarray._reconstruct") => {}
        Some(c) => return Err(fail(ArrayProblem::OtherClass(c.to_string()))),
        None => return Err(fail(ArrayProblem::NotAnArray)),
    }
    let Value::Object { state: Some(state), .. } = v else { return Err(fail(ArrayProblem::NoData)) };
    let Value::Tuple(s) = state.as_ref() else { return Err(fail(ArrayProblem::UnexpectedState)) };
    if s.len() < 5 {
        return Err(fail(ArrayProblem::UnexpectedState));
    }
    let shape: Vec<usize> = match &s[1] {
        Value::Tuple(d) => d.iter().map(|x| if let Value::Int(n) = x { *n as usize } else { 0 }).collect(),
        _ => return Err(fail(ArrayProblem::NoShape)),
    };
    let (kind, order) = match &s[2] {
        Value::Object { args, state, .. } => {
            let kind = args.first().and_then(|a| a.as_str()).unwrap_or("").to_string();
            let order = match state.as_deref() {
                Some(Value::Tuple(t)) => t.get(1).and_then(|o| o.as_str()).unwrap_or("<").to_string(),
                _ => "<".into(),
            };
            (kind, order)
        }
        _ => return Err(fail(ArrayProblem::NoDtype)),
    };
    if order == ">" {
        return Err(fail(ArrayProblem::BigEndian));
    }
    let fortran = matches!(s[3], Value::Bool(true) | Value::Int(1));
    let Value::Bytes(raw) = &s[4] else { return Err(fail(ArrayProblem::NotBytes)) };
    let size = match kind.as_str() {
        "f8" | "i8" | "u8" => 8,
        "f4" | "i4" | "u4" => 4,
        k => return Err(fail(ArrayProblem::UnsupportedKind(k.to_string()))),
    };
    let n: usize = shape.iter().product();
    if raw.len() != n * size {
        return Err(fail(ArrayProblem::SizeMismatch { bytes: raw.len(), shape }));
    }
    let mut data: Vec<f64> = raw
        .chunks_exact(size)
        .map(|c| match kind.as_str() {
            "f8" => f64::from_le_bytes(c.try_into().unwrap_or([0; 8])),
            "i8" => i64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f64,
            "u8" => u64::from_le_bytes(c.try_into().unwrap_or([0; 8])) as f64,
            "f4" => f32::from_le_bytes(c.try_into().unwrap_or([0; 4])) as f64,
            "i4" => i32::from_le_bytes(c.try_into().unwrap_or([0; 4])) as f64,
            _ => u32::from_le_bytes(c.try_into().unwrap_or([0; 4])) as f64,
        })
        .collect();
    if fortran && shape.len() > 1 {
        // Column-major to row-major.
        let mut out = vec![0.0; n];
        let mut idx = vec![0usize; shape.len()];
        for (k, x) in data.iter().enumerate() {
            let mut rest = k;
            for (d, i) in idx.iter_mut().enumerate() {
                *i = rest % shape[d];
                rest /= shape[d];
            }
            let mut r = 0;
            for (d, i) in idx.iter().enumerate() {
                r = r * shape[d] + i;
            }
            out[r] = *x;
        }
        data = out;
    }
    Ok(Array { shape, data })
}

/// A scipy sparse matrix (CSC or CSR) as rows of (column, value).
fn sparse(v: &Value, what: &'static str) -> Result<Vec<Vec<(usize, f64)>>, ArrayError> {
    let fail = |problem| ArrayError { what, problem };
    let class = v.class_name().unwrap_or_default();
    let Value::Object { state: Some(state), .. } = v else { return Err(fail(ArrayProblem::NotSparse)) };
    let field = |key: &'static str| {
        state.get(key).ok_or_else(|| fail(ArrayProblem::SparseWithout { class: class.clone(), key }))
    };
    let shape = field("_shape").or_else(|_| field("shape"))?;
    let (rows, cols) = match shape {
        Value::Tuple(t) if t.len() == 2 => match (&t[0], &t[1]) {
            (Value::Int(r), Value::Int(c)) => (*r as usize, *c as usize),
            _ => return Err(fail(ArrayProblem::BadShape)),
        },
        _ => return Err(fail(ArrayProblem::BadShape)),
    };
    let data = array(field("data")?, what)?.data;
    let indices = array(field("indices")?, what)?.data;
    let indptr = array(field("indptr")?, what)?.data;
    let csc = class.contains("csc");
    let major = if csc { cols } else { rows };
    if indptr.len() != major + 1 || indices.len() != data.len() {
        return Err(fail(ArrayProblem::Inconsistent));
    }
    let mut out = vec![Vec::new(); rows];
    for m in 0..major {
        let span = indptr[m] as usize..indptr[m + 1] as usize;
        let (idx, vals) = (indices.get(span.clone()), data.get(span));
        let (Some(idx), Some(vals)) = (idx, vals) else { return Err(fail(ArrayProblem::OutOfRange)) };
        for (&minor, &value) in idx.iter().zip(vals) {
            let minor = minor as usize;
            let (r, c) = if csc { (minor, m) } else { (m, minor) };
            if r >= rows || c >= cols {
                return Err(fail(ArrayProblem::OutOfRange));
            }
            out[r].push((c, value));
        }
    }
    Ok(out)
}

/// Reads a MANO model file. Errors say what is missing or wrong.
pub fn load_mano(path: &Path) -> Result<ManoModel, ManoError> {
    let bytes = std::fs::read(path).map_err(ManoError::Unreadable)?;
    let root = parse(&bytes).map_err(ManoError::NotPickle)?;
    if !matches!(root, Value::Dict(_)) {
        return Err(ManoError::NotDict);
    }
    let key = |k: &'static str| root.get(k).ok_or(ManoError::Missing(k));
    let v_template = array(key("v_template")?, "v_template")?;
    let nv = v_template.data.len() / 3;
    if v_template.shape != [nv, 3] || nv == 0 {
        return Err(ManoError::Shape { what: "v_template", shape: v_template.shape });
    }
    let f = array(key("f")?, "f")?;
    let shapedirs = array(key("shapedirs")?, "shapedirs")?;
    let posedirs = array(key("posedirs")?, "posedirs")?;
    let weights = array(key("weights")?, "weights")?;
    let kintree = array(key("kintree_table")?, "kintree_table")?;
    let components = array(key("hands_components")?, "hands_components")?;
    let mean = array(key("hands_mean")?, "hands_mean")?;
    let regressor = sparse(key("J_regressor")?, "J_regressor")?;
    let betas = *shapedirs.shape.get(2).unwrap_or(&0);
    if shapedirs.shape.len() != 3 || shapedirs.shape[..2] != [nv, 3] {
        return Err(ManoError::Shape { what: "shapedirs", shape: shapedirs.shape });
    }
    if posedirs.shape != [nv, 3, 135] || weights.shape != [nv, 16] || kintree.shape != [2, 16] {
        return Err(ManoError::Shapes { posedirs: posedirs.shape, weights: weights.shape, kintree: kintree.shape, nv });
    }
    if components.shape != [45, 45] || mean.shape != [45] || regressor.len() != 16 {
        return Err(ManoError::PcaShapes);
    }
    let mut parents = [None; 16];
    for (j, p) in parents.iter_mut().enumerate().skip(1) {
        let v = kintree.data[j];
        if v < 0.0 || v as usize >= j {
            return Err(ManoError::NotATree);
        }
        *p = Some(v as usize);
    }
    if parents != super::PARENTS {
        return Err(ManoError::JointOrder);
    }
    let faces: Vec<[u32; 3]> = f.data.chunks_exact(3).map(|c| [c[0] as u32, c[1] as u32, c[2] as u32]).collect();
    if faces.iter().flatten().any(|&i| i as usize >= nv) {
        return Err(ManoError::MissingVertex);
    }
    let side = if path.file_name().map(|n| n.to_string_lossy().to_lowercase().contains("left")).unwrap_or(false) {
        Side::Left
    } else {
        Side::Right
    };
    let mut m = ManoModel {
        side,
        v_template: v_template.data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        faces,
        shapedirs: shapedirs.data,
        betas,
        posedirs: posedirs.data,
        j_regressor: regressor,
        weights: weights.data.chunks_exact(16).map(|c| std::array::from_fn(|k| c[k])).collect(),
        parents,
        hands_components: components.data.chunks_exact(45).map(|c| c.to_vec()).collect(),
        hands_mean: mean.data,
    };
    close_wrist(&mut m);
    Ok(m)
}

/// Closes every boundary loop with a centre vertex (the loop's mean template, blend shapes and
/// weights) and a fan of triangles that continues the surface's orientation.
fn close_wrist(m: &mut ManoModel) {
    for lp in crate::mesh::boundary::boundary_loops(&m.faces) {
        let n = lp.len() as f64;
        let c = m.v_template.len() as u32;
        let mean3 = |f: &dyn Fn(usize) -> [f64; 3]| {
            let mut s = [0.0; 3];
            for &i in &lp {
                let x = f(i as usize);
                for k in 0..3 {
                    s[k] += x[k] / n;
                }
            }
            s
        };
        m.v_template.push(mean3(&|i| m.v_template[i]));
        let per = |data: &[f64], width: usize| -> Vec<f64> {
            let mut s = vec![0.0; width];
            for &i in &lp {
                for k in 0..width {
                    s[k] += data[i as usize * width + k] / n;
                }
            }
            s
        };
        let sd = per(&m.shapedirs, 3 * m.betas);
        m.shapedirs.extend(sd);
        let pd = per(&m.posedirs, 3 * 135);
        m.posedirs.extend(pd);
        let mut w = [0.0; 16];
        for &i in &lp {
            for (acc, x) in w.iter_mut().zip(&m.weights[i as usize]) {
                *acc += x / n;
            }
        }
        m.weights.push(w);
        for k in 0..lp.len() {
            m.faces.push([lp[k], lp[(k + 1) % lp.len()], c]);
        }
    }
}

impl ManoModel {
    /// v_shaped = v_template + shapedirs . betas (missing betas are 0).
    pub fn shaped(&self, betas: &[f64]) -> Vec<[f64; 3]> {
        let b = self.betas;
        self.v_template
            .iter()
            .enumerate()
            .map(|(v, t)| {
                std::array::from_fn(|c| {
                    t[c] + betas
                        .iter()
                        .take(b)
                        .enumerate()
                        .map(|(k, x)| self.shapedirs[(v * 3 + c) * b + k] * x)
                        .sum::<f64>()
                })
            })
            .collect()
    }

    /// J = J_regressor . v_shaped.
    pub fn joints(&self, shaped: &[[f64; 3]]) -> [[f64; 3]; 16] {
        std::array::from_fn(|j| {
            let mut s = [0.0; 3];
            for &(v, w) in &self.j_regressor[j] {
                for c in 0..3 {
                    s[c] += w * shaped[v][c];
                }
            }
            s
        })
    }
}

/// What DINA optimises a MANO hand in: the first K PCA coefficients (the paper's), or the 45
/// finger axis-angles themselves (an identity basis: the articulation is F - hands_mean).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ManoPoseSpace {
    #[default]
    Pca,
    AxisAngle,
}

/// A MANO hand in pose space `space` (`components` counts for the PCA space only).
pub fn hand_model_in(
    m: &ManoModel,
    betas: &[f64],
    space: ManoPoseSpace,
    components: usize,
    name: String,
) -> super::HandModel {
    match space {
        ManoPoseSpace::Pca => hand_model(m, betas, components, name),
        ManoPoseSpace::AxisAngle => {
            let identity: Vec<Vec<f64>> =
                (0..45).map(|k| (0..45).map(|i| if i == k { 1.0 } else { 0.0 }).collect()).collect();
            let basis = ManoModel { hands_components: identity, ..m.clone() };
            let mut model = hand_model(&basis, betas, 45, name);
            for (k, d) in model.dofs.iter_mut().enumerate() {
                d.name = format!("aa_{k}");
            }
            model
        }
    }
}

/// A [`super::HandModel`] for a MANO model with shape `betas` and the first `components` PCA
/// components as its pose space. Its rest mesh is the pose at zero coefficients (MANO's mean
/// pose, a relaxed hand).
pub fn hand_model(m: &ManoModel, betas: &[f64], components: usize, name: String) -> super::HandModel {
    use crate::geometry::Point3;
    let shaped = m.shaped(betas);
    let joints = m.joints(&shaped);
    let components = components.clamp(1, 45);
    let rig = ManoRig {
        shaped,
        joints,
        posedirs: m.posedirs.clone(),
        components: m.hands_components[..components].to_vec(),
        mean: m.hands_mean.clone(),
        mirrored: false,
    };
    let lists: Vec<Vec<(usize, f64)>> = m
        .weights
        .iter()
        .map(|w| w.iter().enumerate().filter(|(_, x)| **x != 0.0).map(|(j, x)| (j, *x)).collect())
        .collect();
    let joints_p: [Point3<f64>; 16] = std::array::from_fn(|j| Point3::from(joints[j]));
    let tails = joints_p;
    let dofs = (0..components)
        .map(|k| super::Dof {
            name: format!("pca_{k}"),
            joint: 0,
            axis: crate::geometry::Vector3::zeros(),
            lower: -PCA_LIMIT,
            upper: PCA_LIMIT,
            angular: false,
            pivot: None,
        })
        .collect();
    let mut model = super::HandModel {
        name,
        side: m.side,
        rest: crate::mesh::Mesh::new(Vec::new(), m.faces.clone()),
        joints: joints_p,
        tails,
        skin: super::Skin::from_lists(&lists),
        dofs,
        pose_space: super::PoseSpace::Mano(std::sync::Arc::new(rig)),
        tip_landmarks: None,
    };
    // The rest pose is the mean pose: its mesh, and its joints for the palm's frame.
    let zero = model.rest_articulation();
    let frames = super::kinematics::frames(&model, &zero);
    model.rest.vertices = super::kinematics::skin(&model, &frames);
    model.joints = frames.pivot;
    for j in 1..16 {
        let child = (j + 1..16).find(|&c| super::PARENTS[c] == Some(j));
        model.tails[j] = match child {
            Some(c) => model.joints[c],
            None => model.joints[j] + (model.joints[j] - model.joints[super::PARENTS[j].unwrap_or(0)]) * 0.8,
        };
    }
    model.tails[0] = model.joints[4];
    model
}
