//! `caustica._caustica`: the native half of the Python module (`python/caustica/__init__.py`
//! is the other). Everything goes through the renderer crate's own code — the CLI's settings
//! (`cli::render::render_in_memory`), image readers and writers, `diff`, checkpoints — so
//! that Python and the command line make the same images, bit for bit.

use caustica::cli::args::{IntegratorChoice, RadiusArg, RenderArgs, ScheduleChoice};
use caustica::cli::render::{self as cli_render, Context};
use caustica::integrators::sppm::state;
use caustica::scene::Scene;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

pyo3::create_exception!(
    _caustica,
    SceneError,
    PyException,
    "A scene that cannot be loaded: `file`, `line`, `column` and `message` say where and why."
);
pyo3::create_exception!(_caustica, RenderError, PyException, "A render that failed.");

/// "sppm", "path" or "volpath".
fn parse_integrator(s: &str) -> PyResult<IntegratorChoice> {
    match s {
        "sppm" => Ok(IntegratorChoice::Sppm),
        "path" => Ok(IntegratorChoice::Path),
        "volpath" => Ok(IntegratorChoice::Volpath),
        other => Err(PyValueError::new_err(format!(
            "integrator must be \"sppm\", \"path\" or \"volpath\", not {other:?}"
        ))),
    }
}

fn scene_error(py: Python<'_>, e: caustica::scene::SceneError) -> PyErr {
    let err = SceneError::new_err(e.to_string());
    let v = err.value(py);
    let (file, line, col) = match &e.loc {
        Some(l) => (
            Some(l.file.path.display().to_string()),
            Some(l.line),
            Some(l.col),
        ),
        None => (None, None, None),
    };
    let _ = v.setattr("file", file);
    let _ = v.setattr("line", line);
    let _ = v.setattr("column", col);
    let _ = v.setattr("message", e.message.clone());
    err
}

/// A loaded scene.
#[pyclass(module = "caustica._caustica", frozen)]
struct PyScene {
    scene: Arc<Scene>,
    paths: Vec<PathBuf>,
}

#[pymethods]
impl PyScene {
    /// What the scene holds.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.scene;
        let d = PyDict::new(py);
        d.set_item("resolution", (s.film.resolution[0], s.film.resolution[1]))?;
        let b = s.film.pixel_bounds();
        d.set_item("crop_pixels", (b.x0, b.x1, b.y0, b.y1))?;
        d.set_item("lights", s.lights.len())?;
        let powers: Vec<[f32; 3]> = s.lights.iter().map(|l| l.power().to_array()).collect();
        d.set_item("light_powers", powers)?;
        d.set_item("materials", s.materials.len())?;
        d.set_item("integrator", format!("{:?}", s.integrator))?;
        d.set_item(
            "warnings",
            s.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
        )?;
        let name = self
            .paths
            .first()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "(built-in demo scene)".into());
        d.set_item("description", caustica::cli::info::describe(s, &name))?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let r = self.scene.film.resolution;
        format!(
            "<caustica.Scene {} ({}x{}, {} lights)>",
            self.paths
                .first()
                .map(|p| p.display().to_string())
                .unwrap_or_else(|| "demo".into()),
            r[0],
            r[1],
            self.scene.lights.len()
        )
    }
}

/// Loads a scene (an empty path list: the built-in demo scene).
#[pyfunction]
fn load(py: Python<'_>, paths: Vec<PathBuf>) -> PyResult<PyScene> {
    let p = paths.clone();
    let scene = py
        .detach(move || cli_render::load(&p))
        .map_err(|e| scene_error(py, e))?;
    Ok(PyScene {
        scene: Arc::new(scene),
        paths,
    })
}

/// The render's settings, as the CLI takes them.
#[derive(Default)]
struct Settings {
    integrator: Option<String>,
    iterations: Option<u32>,
    photons: Option<u64>,
    radius: Option<f32>,
    spp: Option<u32>,
    seed: Option<u64>,
    time_limit: Option<f64>,
    radius_schedule: Option<String>,
    checkpoint: Option<PathBuf>,
    checkpoint_every: Option<u32>,
    shard: Option<(u32, u32)>,
}

impl Settings {
    /// From a dict of the keyword arguments of `caustica.render` (None: not given).
    fn from_dict(d: &Bound<'_, PyDict>) -> PyResult<Settings> {
        macro_rules! get {
            ($key:literal) => {
                match d.get_item($key)? {
                    Some(v) if !v.is_none() => Some(
                        v.extract()
                            .map_err(|e: PyErr| PyValueError::new_err(format!("{}: {e}", $key)))?,
                    ),
                    _ => None,
                }
            };
        }
        Ok(Settings {
            integrator: get!("integrator"),
            iterations: get!("iterations"),
            photons: get!("photons"),
            radius: get!("radius"),
            spp: get!("spp"),
            seed: get!("seed"),
            time_limit: get!("time_limit"),
            radius_schedule: get!("radius_schedule"),
            checkpoint: get!("checkpoint"),
            checkpoint_every: get!("checkpoint_every"),
            shard: get!("shard"),
        })
    }
}

fn render_args(paths: &[PathBuf], s: &Settings) -> PyResult<RenderArgs> {
    let bad = |m: String| PyValueError::new_err(m);
    let mut a = RenderArgs {
        scenes: paths.to_vec(),
        quiet: true,
        ..Default::default()
    };
    a.integrator = s.integrator.as_deref().map(parse_integrator).transpose()?;
    a.iterations = s.iterations;
    a.photons = s.photons;
    a.spp = s.spp;
    a.seed = s.seed;
    if let Some(r) = s.radius {
        if !(r > 0.0 && r.is_finite()) {
            return Err(bad(format!("radius must be a positive number, not {r}")));
        }
        a.radius = Some(RadiusArg::World(r));
    }
    if let Some(t) = s.time_limit {
        if !(0.0..1e15).contains(&t) {
            return Err(bad(format!(
                "time_limit must lie in [0, 1e15) seconds, not {t}"
            )));
        }
        a.time_limit = Some(Duration::from_secs_f64(t));
    }
    a.radius_schedule = match s.radius_schedule.as_deref() {
        None => None,
        Some("perpixel") => Some(ScheduleChoice::Perpixel),
        Some("global") => Some(ScheduleChoice::Global),
        Some(o) => {
            return Err(bad(format!(
                "radius_schedule must be \"perpixel\" or \"global\", not {o:?}"
            )))
        }
    };
    a.checkpoint = s.checkpoint.clone();
    a.checkpoint_every = s.checkpoint_every;
    if let Some((k, n)) = s.shard {
        if n == 0 || k >= n {
            return Err(bad(format!("shard ({k}, {n}) does not exist")));
        }
        a.shard = Some(caustica::cli::args::ShardArg::Fixed { index: k, count: n });
    }
    Ok(a)
}

/// (H, W, 3) float32 from row-major RGB.
fn to_numpy<'py>(
    py: Python<'py>,
    w: usize,
    h: usize,
    px: &[[f32; 3]],
) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f32> = px.iter().flatten().copied().collect();
    Ok(PyArray1::from_vec(py, flat).reshape([h, w, 3])?.into_any())
}

fn from_numpy(image: &Bound<'_, PyAny>) -> PyResult<caustica::imageio::RgbImage> {
    let arr = image.cast::<numpy::PyArray3<f32>>().map_err(|_| {
        PyValueError::new_err("the image must be a float32 numpy array of shape (H, W, 3)")
    })?;
    let shape = arr.shape().to_vec();
    if shape.len() != 3 || shape[2] != 3 {
        return Err(PyValueError::new_err(format!(
            "the image must have shape (H, W, 3), not {shape:?}"
        )));
    }
    let ro = arr.readonly();
    let v = ro.as_array();
    let pixels = (0..shape[0])
        .flat_map(|y| (0..shape[1]).map(move |x| (y, x)))
        .map(|(y, x)| [v[[y, x, 0]], v[[y, x, 1]], v[[y, x, 2]]])
        .collect();
    Ok(caustica::imageio::RgbImage {
        width: shape[1],
        height: shape[0],
        pixels,
    })
}

/// Renders; returns (image, stats JSON). Ctrl-C (KeyboardInterrupt) and a progress callback
/// that raises stop the render after the current iteration and re-raise.
#[pyfunction]
#[pyo3(signature = (scene, settings, nthreads=None, progress=None, resume=None))]
fn render<'py>(
    py: Python<'py>,
    scene: &PyScene,
    settings: &Bound<'py, PyDict>,
    nthreads: Option<usize>,
    progress: Option<Py<PyAny>>,
    resume: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, String)> {
    let args = render_args(&scene.paths, &Settings::from_dict(settings)?)?;
    let stop = Arc::new(AtomicBool::new(false));
    let raised: Arc<Mutex<Option<PyErr>>> = Arc::new(Mutex::new(None));
    let hook = {
        let (stop, raised) = (stop.clone(), raised.clone());
        Arc::new(
            move |done: u32, total: u32, photons: u64, elapsed: Duration| {
                Python::attach(|py| {
                    let r = py.check_signals().and_then(|_| match &progress {
                        Some(cb) => cb
                            .call1(py, (done, total, photons, elapsed.as_secs_f64()))
                            .map(|_| ()),
                        None => Ok(()),
                    });
                    if let Err(e) = r {
                        raised.lock().unwrap().get_or_insert(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                })
            },
        ) as cli_render::ProgressHook
    };
    let resume = match resume {
        Some(p) => Some(Arc::new(state::read(&p).map_err(RenderError::new_err)?)),
        None => None,
    };
    let context = Context {
        command_line: Vec::new(),
        resume,
        on_progress: Some(hook),
    };
    let sc = scene.scene.clone();
    let result = py.detach(|| {
        let run = || cli_render::render_in_memory(&sc, &args, &context, &stop);
        match nthreads {
            Some(n) => rayon::ThreadPoolBuilder::new()
                .num_threads(n.clamp(1, 1024))
                .build()
                .map_err(|e| caustica::integrators::sppm::RenderError::Scene(e.to_string()))
                .and_then(|pool| pool.install(run)),
            None => run(),
        }
    });
    if let Some(e) = raised.lock().unwrap().take() {
        return Err(e);
    }
    let (report, set, path) = result.map_err(|e| RenderError::new_err(e.to_string()))?;
    if report.image.is_empty() {
        return Err(RenderError::new_err(
            "the render stopped before its first iteration completed: there is no image",
        ));
    }
    let stats = caustica::cli::stats::Stats::new(&scene.paths, &report, set, path).to_json();
    let px: Vec<[f32; 3]> = report.image.iter().map(|p| p.to_array()).collect();
    Ok((to_numpy(py, report.width, report.height, &px)?, stats))
}

/// Reads an EXR, PFM or PNG image (linear RGB) as (H, W, 3) float32.
#[pyfunction]
fn read<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let img = caustica::imageio::read_image(&path)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.message))?
        .image;
    to_numpy(py, img.width, img.height, &img.pixels)
}

/// Writes (H, W, 3) float32 as EXR, PFM or PNG (by extension), atomically.
#[pyfunction]
fn write(path: PathBuf, image: &Bound<'_, PyAny>) -> PyResult<()> {
    let img = from_numpy(image)?;
    caustica::imageio::write_image(&path, &img)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.message))
}

/// `caustica diff`'s statistics of A against the reference B.
#[pyfunction]
fn diff<'py>(
    py: Python<'py>,
    a: &Bound<'_, PyAny>,
    b: &Bound<'_, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let to_image = |i: caustica::imageio::RgbImage| caustica::diff::Image {
        width: i.width,
        height: i.height,
        pixels: i.pixels,
    };
    let s = caustica::diff::diff_stats(&to_image(from_numpy(a)?), &to_image(from_numpy(b)?))
        .map_err(PyValueError::new_err)?;
    let d = PyDict::new(py);
    d.set_item("mean_a", s.mean_a)?;
    d.set_item("mean_b", s.mean_b)?;
    d.set_item("rmse", s.rmse)?;
    d.set_item("rel_mse", s.rel_mse)?;
    d.set_item("max_abs", s.max_abs)?;
    d.set_item("pixels", s.pixels)?;
    d.set_item("non_finite_a", s.non_finite_a)?;
    d.set_item("non_finite_b", s.non_finite_b)?;
    Ok(d)
}

/// Merges shard checkpoints into the single-process image.
#[pyfunction]
fn merge<'py>(py: Python<'py>, parts: Vec<PathBuf>) -> PyResult<Bound<'py, PyAny>> {
    let mut loaded = Vec::new();
    for p in &parts {
        loaded.push((
            p.display().to_string(),
            state::read(p).map_err(RenderError::new_err)?,
        ));
    }
    let merged = state::merge(&loaded).map_err(RenderError::new_err)?;
    let (w, h) = merged.size();
    let img = state::global_image(&merged).expect("a merge is of the global schedule");
    let px: Vec<[f32; 3]> = img.iter().map(|p| p.to_array()).collect();
    to_numpy(py, w, h, &px)
}

/// The scene files recorded in a checkpoint.
#[pyfunction]
fn checkpoint_scenes(path: PathBuf) -> PyResult<Vec<String>> {
    let ck = state::read(&path).map_err(RenderError::new_err)?;
    Ok(ck.meta.identity.scenes)
}

#[pymodule]
fn _caustica(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("RenderError", m.py().get_type::<RenderError>())?;
    m.add_class::<PyScene>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(write, m)?)?;
    m.add_function(wrap_pyfunction!(diff, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_function(wrap_pyfunction!(checkpoint_scenes, m)?)?;
    Ok(())
}
