//! `dina._dina`: the native half of the `dina` Python package. It wraps the library pipeline
//! ([`dina::pipeline::Analogy`] and [`dina::pipeline::run`]; with the `record` feature,
//! [`dina::recorder::session`] for `record=`), not the CLI, so a Python run is the same
//! computation as `dina run`. Arrays cross as little-endian `bytes` (f64 vertices,
//! u32 faces); `dina/__init__.py` turns them into numpy arrays. Every call that computes
//! releases the GIL.

use dina::demo::overrides::Override;
use dina::demo::{Anchor, Demo, MeshSource, Object};
use dina::geometry::{Matrix4, Point3};
use dina::interface::cache::{default_folder, InterfaceCache};
use dina::mesh::Mesh;
use dina::pipeline::run::{Follower, Progress, RunContext, RunOutput};
use dina::pipeline::{Analogy, Options};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

pyo3::create_exception!(
    dina,
    DinaError,
    PyException,
    "An input dina cannot use, or a run that failed; the message says what to do."
);

fn error(message: impl std::fmt::Display) -> PyErr {
    DinaError::new_err(message.to_string())
}

/// One interface cache for the process: a demo used against many targets pays for its IBS once
/// (and once across processes, through the same folder `dina run` uses).
fn cache() -> &'static InterfaceCache {
    static CACHE: OnceLock<InterfaceCache> = OnceLock::new();
    CACHE.get_or_init(|| InterfaceCache::new(16).with_folder_if(default_folder()))
}

/// A mesh from the byte buffers of an (n, 3) float64 and an (m, 3) uint32 array.
fn mesh_from_bytes(what: &str, vertices: &[u8], faces: &[u8]) -> PyResult<Mesh> {
    if !vertices.len().is_multiple_of(24) || !faces.len().is_multiple_of(12) {
        return Err(error(format!("{what}: vertices must be (n, 3) float64 and faces (m, 3) integer arrays")));
    }
    let f = |c: &[u8]| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]));
    let u = |c: &[u8]| u32::from_le_bytes(c.try_into().unwrap_or([0; 4]));
    let v = vertices.chunks_exact(24).map(|c| Point3::new(f(&c[0..8]), f(&c[8..16]), f(&c[16..24]))).collect();
    let t = faces.chunks_exact(12).map(|c| [u(&c[0..4]), u(&c[4..8]), u(&c[8..12])]).collect();
    Ok(Mesh::new(v, t))
}

fn vertex_bytes<'py>(py: Python<'py>, points: &[Point3<f64>]) -> Bound<'py, PyBytes> {
    let bytes: Vec<u8> = points.iter().flat_map(|p| [p.x, p.y, p.z]).flat_map(f64::to_le_bytes).collect();
    PyBytes::new(py, &bytes)
}

fn index_bytes<'py, const N: usize>(py: Python<'py>, rows: &[[u32; N]]) -> Bound<'py, PyBytes> {
    let bytes: Vec<u8> = rows.iter().flatten().flat_map(|i| i.to_le_bytes()).collect();
    PyBytes::new(py, &bytes)
}

fn f64_bytes<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyBytes> {
    PyBytes::new(py, &values.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>())
}

/// A 4x4 transform from 16 row-major numbers, checked as demo files' transforms are.
fn transform(what: &str, rows: Option<Vec<f64>>) -> PyResult<Matrix4<f64>> {
    let Some(rows) = rows else { return Ok(Matrix4::identity()) };
    if rows.len() != 16 {
        return Err(error(format!("{what}: a 4x4 matrix (16 numbers, row-major), got {} numbers", rows.len())));
    }
    let m = Matrix4::from_row_slice(&rows);
    dina::geometry::transform::validate_affine(&m).map_err(|e| error(format!("{what}: {e}")))?;
    Ok(m)
}

/// A demo (`dina.Demo`): the anchor, the source and the method's settings, as a demo file
/// gives them.
#[pyclass(name = "Demo", module = "dina._dina", frozen)]
struct PyDemo {
    demo: Demo,
    /// Read from the file at `demo.path` (else made in memory, `path` only its name).
    from_file: bool,
}

#[pymethods]
impl PyDemo {
    /// The file it came from (or the name it was given).
    #[getter]
    fn path(&self) -> String {
        self.demo.path.display().to_string()
    }

    /// Whether the anchor is a hand (DINA runs after RINA) or a rigid object (RINA alone).
    #[getter]
    fn is_hand(&self) -> bool {
        matches!(self.demo.anchor, Anchor::Hand(_))
    }

    /// The method's settings as JSON: interface, objective, rina, dina, preset.
    fn settings_json(&self) -> String {
        let d = &self.demo;
        serde_json::json!({
            "interface": &d.interface, "objective": &d.objective, "rina": &d.rina, "dina": &d.dina, "preset": d.preset,
        })
        .to_string()
    }

    /// A copy with `SECTION.FIELD=VALUE` settings applied (the value in TOML), checked as
    /// `dina eval`'s variant overrides are.
    fn with_settings(&self, settings: Vec<String>) -> PyResult<PyDemo> {
        let mut demo = self.demo.clone();
        for s in &settings {
            let o = Override::parse(s).map_err(|e| error(format!("setting {s}: {e}")))?;
            o.apply(&mut demo).map_err(|e| error(format!("setting {s}: {e}")))?;
        }
        Ok(PyDemo { demo, from_file: self.from_file })
    }

    fn __repr__(&self) -> String {
        let kind = match &self.demo.anchor {
            Anchor::Hand(_) => "hand",
            Anchor::Rigid(_) => "rigid",
        };
        format!(
            "dina.Demo({}: {} anchor {} holding {})",
            self.demo.path.display(),
            kind,
            self.demo.anchor.name(),
            self.demo.source.mesh.name()
        )
    }
}

/// Reads a demo file (TOML, as `dina run` does).
#[pyfunction]
fn load_demo(py: Python<'_>, path: PathBuf) -> PyResult<PyDemo> {
    let demo = py.detach(|| Demo::load(&path)).map_err(error)?;
    Ok(PyDemo { demo, from_file: true })
}

/// Parses demo text (a demo file's TOML) named `path` (relative mesh paths are taken from its
/// folder); `meshes` maps "anchor" or "source" to (vertices, faces) byte buffers that replace
/// the mesh the text names for that object.
#[pyfunction]
fn parse_demo(text: &str, path: PathBuf, meshes: Vec<(String, Vec<u8>, Vec<u8>)>) -> PyResult<PyDemo> {
    let mut demo = Demo::parse(text, &path).map_err(error)?;
    for (role, vertices, faces) in meshes {
        let name = format!("{} ({role}, given as arrays)", path.display());
        let mesh =
            MeshSource::Memory { name: name.clone(), mesh: Arc::new(mesh_from_bytes(&name, &vertices, &faces)?) };
        match (role.as_str(), &mut demo.anchor) {
            ("anchor", Anchor::Rigid(o)) => o.mesh = mesh,
            ("anchor", Anchor::Hand(_)) => return Err(error("anchor: a hand anchor takes no mesh arrays")),
            ("source", _) => demo.source.mesh = mesh,
            (other, _) => return Err(error(format!("no object '{other}' in a demo (anchor or source)"))),
        }
    }
    Ok(PyDemo { demo, from_file: false })
}

/// A built-in object's mesh (`dina run --target builtin:NAME`), as (vertices, faces) bytes.
#[pyfunction]
fn builtin_mesh<'py>(py: Python<'py>, name: &str) -> PyResult<(Bound<'py, PyBytes>, Bound<'py, PyBytes>)> {
    let mesh = dina::builtin::by_name(name).ok_or_else(|| {
        error(format!("no built-in object '{name}'; the built-ins are {}", dina::builtin::NAMES.join(", ")))
    })?;
    Ok((vertex_bytes(py, &mesh.vertices), index_bytes(py, &mesh.triangles)))
}

/// The names of the built-in objects.
#[pyfunction]
fn builtin_names() -> Vec<&'static str> {
    dina::builtin::NAMES.to_vec()
}

/// The demo's interface (paper section 3.1): the IBS of the anchor's and the source's samples,
/// the ITF (anchor samples sharing a Voronoi face with a source sample) and each ITF point's
/// distance to the source. Returns a dict of bytes buffers and counts.
#[pyfunction]
fn itf<'py>(py: Python<'py>, demo: &PyDemo) -> PyResult<Bound<'py, PyDict>> {
    let d = &demo.demo;
    let weld = dina::mesh::load::DEFAULT_WELD_TOLERANCE;
    let interaction = py.detach(|| dina::pipeline::demo_interface(d, weld, cache()));
    let interaction = interaction.map_err(error)?;
    let out = PyDict::new(py);
    let itf = &interaction.itf;
    out.set_item(
        "itf_indices",
        PyBytes::new(py, &itf.indices.iter().flat_map(|i| i.to_le_bytes()).collect::<Vec<_>>()),
    )?;
    out.set_item("itf_points", vertex_bytes(py, &itf.points))?;
    out.set_item("itf_distances", f64_bytes(py, &itf.distance))?;
    out.set_item("itf_closest", vertex_bytes(py, &itf.closest))?;
    out.set_item("anchor_samples", vertex_bytes(py, &interaction.anchor_samples.points))?;
    out.set_item("source_samples", vertex_bytes(py, &interaction.source_samples.points))?;
    out.set_item("ibs_vertices", vertex_bytes(py, &interaction.ibs.vertices))?;
    out.set_item("ibs_triangles", index_bytes(py, &interaction.ibs.triangles))?;
    out.set_item("ibs_pairs", index_bytes(py, &interaction.ibs.pairs))?;
    Ok(out)
}

/// What `run` brings back: the report (the JSON of `dina run --output`), the final anchor and
/// RINA's (world coordinates), the target as used, and the warnings.
type RunResult<'py> = Bound<'py, PyDict>;

/// The analogy of `demo` on a target (paper section 3.2): RINA, then DINA for a hand, and the
/// scores, as `dina run` with the same inputs runs it. `target` is (vertices, faces) bytes or a
/// mesh file (or builtin:NAME); `preset` and `seed` as `dina run --preset/--seed`; `variant` as
/// `dina run --variant`; `record` writes the recording `dina run --record` writes; `threads`
/// runs this analogy on its own pool of that many threads, at most one a core (default: the
/// shared pool of all cores). Results do not depend on the thread count.
#[pyfunction]
#[pyo3(signature = (demo, target, target_name, target_transform=None, seed=None, preset=None, variant="dina", score="all", record=None, threads=None))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    demo: &PyDemo,
    target: Bound<'py, PyAny>,
    target_name: String,
    target_transform: Option<Vec<f64>>,
    seed: Option<u64>,
    preset: Option<&str>,
    variant: &str,
    score: &str,
    record: Option<PathBuf>,
    threads: Option<usize>,
) -> PyResult<RunResult<'py>> {
    let t0 = Instant::now();
    let preset = match preset {
        Some(p) => Some(p.parse::<dina::demo::preset::Preset>().map_err(|e| error(format!("preset: {e}")))?),
        None => None,
    };
    let d =
        dina::demo::AsRun { preset, seed, ..Default::default() }.apply(&demo.demo).map_err(|e| error(e.to_string()))?;
    let variant = dina::pipeline::variant(variant).map_err(|e| error(format!("variant: {e}")))?;
    let score = score.parse().map_err(|e| error(format!("score: {e}")))?;
    let transform = transform("target_transform", target_transform)?;
    let mesh = if let Ok((v, f)) = target.extract::<(Vec<u8>, Vec<u8>)>() {
        MeshSource::Memory { name: target_name.clone(), mesh: Arc::new(mesh_from_bytes(&target_name, &v, &f)?) }
    } else if let Ok(text) = target.extract::<String>() {
        MeshSource::parse(&text, Path::new("")).map_err(|e| error(format!("target: {e}")))?
    } else {
        return Err(error("target: (vertices, faces) arrays, or a mesh file's path, or builtin:NAME"));
    };
    if record.is_some() && !cfg!(feature = "record") {
        return Err(error(
            "record: this build of the dina package has no recorder (it was built without the `record` feature, which `pip install ./python` turns on)",
        ));
    }
    let target = Object { mesh, transform };
    // The recording is checked as `dina run --record` is: never over the demo's files or the
    // target, and a file that can be written. A demo made in memory has a name, not a file.
    if let Some(p) = &record {
        let mut files = dina::outputs::Files::default();
        if demo.from_file {
            files.demo(&d);
        } else {
            files.demo_in_memory(&d);
        }
        files.object("target", &target).output("record", Some(p), dina::outputs::Written::Recording);
        files.check().map_err(|e| error(e.to_string()))?;
    }
    let options = Options { variant, score, ..Options::default() };
    // With `threads`, the preparation and the optimisers run on a pool of their own; the calling
    // thread (outside it) follows the optimisers, as the CLI's main thread does.
    let work = |pool: Option<&rayon::ThreadPool>| -> PyResult<_> {
        let prepare = || Analogy::prepare(&d, &target, &options, cache()).map_err(error);
        let analogy = match pool {
            Some(p) => p.install(prepare)?,
            None => prepare()?,
        };
        let finished = match &record {
            None => {
                let context = RunContext { target_name: &target_name, pool, started: t0 };
                let mut progress = Progress::new(&analogy);
                let mut followers: [&mut dyn Follower; 1] = [&mut progress];
                dina::pipeline::run::run(&analogy, &mut followers, &dina::cancel::Cancel::new(), context)
                    .map_err(error)?
            }
            Some(file) => recorded(&analogy, &target, &target_name, file, pool, t0)?,
        };
        let final_mesh = analogy.final_mesh(&finished.outcome);
        let rina_mesh = analogy.rina_mesh(finished.outcome.rigid_pose());
        let mut warnings = analogy.warnings.clone();
        warnings.extend(finished.outcome.warnings.iter().cloned());
        Ok((finished.report_json, final_mesh, rina_mesh, analogy.setup.target.clone(), warnings))
    };
    // At most one thread a core (more only slow the work; results never depend on it).
    let cores = dina::parallel::cores();
    let threads = threads.map(|n| dina::parallel::useful_threads(n, cores).map(|t| (n, t))).transpose();
    let threads = threads.map_err(|e| error(format!("threads: {e}")))?;
    let result = py.detach(|| match threads {
        None => work(None),
        Some((_, n)) => work(Some(
            &rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| error(format!("threads: cannot start {n} threads ({e})")))?,
        )),
    });
    let (report, final_mesh, rina_mesh, target_mesh, mut warnings) = result?;
    if let Some((asked, n)) = threads.filter(|(asked, n)| n < asked) {
        warnings.push(format!("threads = {asked} is more than the {cores} cores here: ran {n}"));
    }
    let out = PyDict::new(py);
    out.set_item("report", report)?;
    out.set_item("vertices", vertex_bytes(py, &final_mesh.vertices))?;
    out.set_item("faces", index_bytes(py, &final_mesh.triangles))?;
    out.set_item("rina_vertices", vertex_bytes(py, &rina_mesh.vertices))?;
    out.set_item("rina_faces", index_bytes(py, &rina_mesh.triangles))?;
    out.set_item("target_vertices", vertex_bytes(py, &target_mesh.vertices))?;
    out.set_item("target_faces", index_bytes(py, &target_mesh.triangles))?;
    out.set_item("warnings", warnings)?;
    Ok(out)
}

/// The run of `analogy`, recorded to `file` as `dina run --record` records it.
#[cfg(feature = "record")]
fn recorded(
    analogy: &Analogy,
    target: &Object,
    target_name: &str,
    file: &Path,
    pool: Option<&rayon::ThreadPool>,
    started: Instant,
) -> PyResult<RunOutput> {
    use dina::recorder::session::{self, Session};
    let sinks = [dina::recorder::Sink::File(file.to_path_buf())];
    let session = Session { target, target_name, sinks: &sinks, record: Default::default(), pool };
    let (finished, _) = session::run(analogy, &session, &dina::cancel::Cancel::new(), started).map_err(error)?;
    Ok(finished)
}

/// Never called: `run` refuses `record` first in a build without the recorder.
#[cfg(not(feature = "record"))]
fn recorded(
    _: &Analogy,
    _: &Object,
    _: &str,
    _: &Path,
    _: Option<&rayon::ThreadPool>,
    _: Instant,
) -> PyResult<RunOutput> {
    Err(error("record: this build of the dina package has no recorder"))
}

#[pymodule]
fn _dina(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DinaError", m.py().get_type::<DinaError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyDemo>()?;
    m.add_function(wrap_pyfunction!(load_demo, m)?)?;
    m.add_function(wrap_pyfunction!(parse_demo, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_names, m)?)?;
    m.add_function(wrap_pyfunction!(itf, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(eval, m)?)?;
    Ok(())
}

/// What `eval` reports while it runs: notes and warnings kept for the result, and with
/// `progress` a line on stderr a finished job.
#[derive(Default)]
struct EvalReport {
    print: bool,
    jobs: (std::sync::atomic::AtomicUsize, std::sync::atomic::AtomicUsize),
    notes: std::sync::Mutex<Vec<String>>,
    warnings: std::sync::Mutex<Vec<String>>,
}

impl dina::eval::Progress for EvalReport {
    fn start(&self, stage: dina::eval::Stage, total: usize) {
        if stage == dina::eval::Stage::Jobs {
            self.jobs.1.store(total, std::sync::atomic::Ordering::Relaxed);
        }
    }
    fn step(&self, stage: dina::eval::Stage) {
        if self.print && stage == dina::eval::Stage::Jobs {
            let done = self.jobs.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            eprintln!("dina eval: {done}/{} jobs", self.jobs.1.load(std::sync::atomic::Ordering::Relaxed));
        }
    }
    fn note(&self, text: &str) {
        self.notes.lock().unwrap_or_else(|e| e.into_inner()).push(text.to_string());
    }
    fn warning(&self, text: &str) {
        self.warnings.lock().unwrap_or_else(|e| e.into_inner()).push(text.to_string());
    }
}

/// The evaluation of a manifest (`dina eval MANIFEST --out OUT`, the same engine): runs the jobs
/// not in OUT/results.jsonl yet and writes the table. `shard` as `dina eval --shard`. Returns a
/// dict: the table's rows (one a variant, the columns of table.csv), its markdown, the files
/// written, the job counts, the failed jobs' errors, and the notes and warnings.
#[pyfunction]
#[pyo3(signature = (manifest, out, shard=None, no_cache=false, keep_meshes=false, progress=false))]
fn eval<'py>(
    py: Python<'py>,
    manifest: PathBuf,
    out: PathBuf,
    shard: Option<String>,
    no_cache: bool,
    keep_meshes: bool,
    progress: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let env = |name: &str| std::env::var(name).ok();
    let shard = dina::eval::shard::shard(shard.as_deref(), &env).map_err(error)?;
    let settings = dina::eval::Settings { shard, keep_meshes, no_cache };
    let report = EvalReport { print: progress, ..EvalReport::default() };
    let finished = py
        .detach(|| {
            let plan = dina::eval::Plan::load(&manifest).map_err(|e| e.to_string())?;
            let out = shard.folder(&out);
            // As `dina eval` checks them: no file written in `out` is an input.
            dina::eval::check_files(&plan, &out, "out", []).map_err(|e| e.to_string())?;
            dina::eval::run(&plan, &out, &settings, &dina::cancel::Cancel::new(), &report).map_err(|e| e.to_string())
        })
        .map_err(error)?;
    let rows = pyo3::types::PyList::empty(py);
    for r in &finished.table.rows {
        let row = PyDict::new(py);
        row.set_item("variant", &r.variant)?;
        for (k, v) in [("pairs", r.pairs), ("seeds", r.seeds), ("runs", r.runs), ("failed", r.failed)] {
            row.set_item(k, v)?;
        }
        row.set_item("f1_undefined", r.f1_undefined)?;
        for (k, v) in [
            ("precision", r.precision),
            ("recall", r.recall),
            ("f1", r.f1),
            ("penetration_cm3", r.penetration_cm3),
            ("dv_cm3", r.dv_cm3),
            ("ibs_difference", r.ibs_difference),
            ("ibs_zhao", r.ibs_zhao),
        ] {
            row.set_item(k, v)?;
        }
        rows.append(row)?;
    }
    let failed: Vec<(String, String)> =
        finished.failed().iter().map(|r| (r.key.clone(), r.error.clone().unwrap_or_default())).collect();
    let result = PyDict::new(py);
    result.set_item("rows", rows)?;
    result.set_item("markdown", &finished.table.markdown)?;
    result.set_item("out", finished.out.display().to_string())?;
    result.set_item("results", finished.results.display().to_string())?;
    result.set_item("jobs_run", finished.counts.to_run)?;
    result.set_item("jobs_done_before", finished.counts.done)?;
    result.set_item("failed", failed)?;
    result.set_item("notes", report.notes.into_inner().unwrap_or_default())?;
    result.set_item("warnings", report.warnings.into_inner().unwrap_or_default())?;
    Ok(result)
}
