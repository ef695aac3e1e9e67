//! `Scenario`: a scenario file loaded and validated by the rig, its keys read, and changed
//! copies derived from dotted keys, with the CLI's one-line errors as `ScenarioError`.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::exceptions::{PyKeyError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PySequence, PyString, PyTuple};

use numpy::PyArray1;
use scorbot_sim::controller::TravelDirection;
use scorbot_sim::sweep::SweepSpec;
use scorbot_sim::sweep::plan::variant_on;

use crate::boundary::{ScenarioError, guarded};

/// A validated scenario: what `scorbot-sim run` replays.
///
/// Keys are dotted and in the file's own units (`plant.friction`, `controller.setpoint_kgf`,
/// `workpiece.segments[0].line_mm`); the properties ending in `_m`, `_n`, `_s` are SI.
/// `(name, text)` of a file of the repository's `scenarios/`.
macro_rules! shipped {
    ($name:literal) => {
        (
            $name,
            include_str!(concat!("../../scenarios/", $name, ".toml")),
        )
    };
}

/// The repository's scenarios, compiled in: [`Scenario::shipped`].
const SHIPPED: &[(&str, &str)] = &[
    shipped!("fig07_fuzzy_vs_constant"),
    shipped!("fig08_friction"),
    shipped!("fig08_friction_uncompensated"),
    shipped!("fig08_path"),
    shipped!("fig08_real_arm"),
    shipped!("fig09_point_a"),
    shipped!("fig10_point_b"),
    shipped!("fig11_point_c"),
    shipped!("fig12_point_d"),
    shipped!("fig13_point_e"),
    shipped!("user_contour_example"),
];

#[pyclass(module = "scorbot_sim", frozen)]
pub struct Scenario {
    pub inner: Arc<scorbot_sim::scenario::Scenario>,
}

impl Scenario {
    pub fn new(inner: scorbot_sim::scenario::Scenario) -> Self {
        Self {
            inner: Arc::new(inner),
        }
    }
}

#[pymethods]
impl Scenario {
    /// Reads and validates the scenario file at `path`; raises `ScenarioError` naming the
    /// file and the key or line, as the CLI does.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        guarded(|| {
            scorbot_sim::scenario::Scenario::load(&path)
                .map(Self::new)
                .map_err(|e| ScenarioError::new_err(e.to_string()))
        })
    }

    /// The scenario's name (its output folder under `runs/`).
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_owned()
    }

    /// The file it was read from; relative paths in it resolve from its folder.
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.path.clone()
    }

    /// The plant it runs on: `"rapier"` (the arm in the rapier world) or `"ideal"` (the
    /// spring wall).
    #[getter]
    fn plant(&self) -> &'static str {
        self.inner.spec.plant.kind.key()
    }

    /// The control period, s.
    #[getter]
    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    /// The contact-force set point, N.
    #[getter]
    fn setpoint_n(&self) -> f64 {
        self.inner.setpoint_n()
    }

    /// The simulated-time limit of a run, s.
    #[getter]
    fn max_duration_s(&self) -> f64 {
        self.inner.max_duration_s
    }

    /// The probe's radius, m.
    #[getter]
    fn tool_radius_m(&self) -> f64 {
        self.inner.tool_radius_m
    }

    /// The contact's stiffness (flexure or ideal spring), N/m.
    #[getter]
    fn stiffness_n_per_m(&self) -> f64 {
        self.inner.stiffness_n_per_m
    }

    /// The workpiece contour's length, m.
    #[getter]
    fn perimeter_m(&self) -> f64 {
        self.inner.workpiece.contour().perimeter()
    }

    /// The tool centre's start, task frame, m: `[x, y, z]`.
    #[getter]
    fn start_t(&self) -> [f64; 3] {
        let start = self.inner.tool_start_t();
        [start.x, start.y, start.z]
    }

    /// What a controller of your own reads from the scenario, in SI units and the task frame:
    /// `period_s`, `setpoint_n`, `direction` (`"ccw"` or `"cw"`, seen from +z),
    /// `search_direction_t` (unit, shape (2,)), `contact_threshold_n`, `contact_lost_n`,
    /// `max_force_n`, `max_contact_loss_s`, `max_approach_distance_m`, `feed_max_speed_m_s`,
    /// and what the rig believes of its probe: `believed_tool_radius_m`,
    /// `believed_stiffness_n_per_m` (the calibrations the radius compensation uses).
    fn controller_settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let config = self.inner.controller.config();
        let compensation = &self.inner.compensation;
        let search = config.search_direction_t.normalize();
        let direction = match config.direction {
            TravelDirection::CounterClockwise => "ccw",
            TravelDirection::Clockwise => "cw",
        };
        let settings = PyDict::new(py);
        settings.set_item("period_s", config.period_s)?;
        settings.set_item("setpoint_n", config.setpoint_n)?;
        settings.set_item("direction", direction)?;
        settings.set_item(
            "search_direction_t",
            PyArray1::from_slice(py, search.as_slice()),
        )?;
        settings.set_item("contact_threshold_n", config.contact_threshold_n)?;
        settings.set_item("contact_lost_n", config.contact_lost_n)?;
        settings.set_item("max_force_n", config.max_force_n)?;
        settings.set_item("max_contact_loss_s", config.max_contact_loss_s)?;
        settings.set_item("max_approach_distance_m", config.max_approach_distance_m)?;
        settings.set_item("feed_max_speed_m_s", config.feed.max_speed_m_s)?;
        settings.set_item("believed_tool_radius_m", compensation.tool_radius_m)?;
        settings.set_item(
            "believed_stiffness_n_per_m",
            self.inner.believed_stiffness_n_per_m,
        )?;
        Ok(settings)
    }

    /// Every key with its value, defaults filled in: `{dotted key: value}` in the file's units.
    fn keys<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for (key, value) in self.inner.keys() {
            dict.set_item(key, to_python(py, &value)?)?;
        }
        Ok(dict)
    }

    /// The value at a dotted key, in the file's units; `KeyError` if the scenario has none.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let doc = self.inner.document();
        match scorbot_sim::scenario::keys::get(&doc, key) {
            Some(value) => to_python(py, value),
            None => Err(PyKeyError::new_err(format!(
                "{}: the scenario has no key `{key}`",
                self.inner.path.display()
            ))),
        }
    }

    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        self.get(py, key)
    }

    /// A copy with each dotted key of `changes` set to its value (numbers, text, booleans,
    /// lists, dicts for tables), validated as a scenario file is: raises `ScenarioError`
    /// naming this scenario's file and the key, as the CLI would for a file with that change.
    fn with_changes(&self, changes: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut parsed = Vec::with_capacity(changes.len());
        for (key, value) in changes.iter() {
            let key: String = key.extract().map_err(|_| {
                PyTypeError::new_err(format!("a change's key must be a dotted str, not {key:?}"))
            })?;
            let value = from_python(&value).map_err(|message| {
                ScenarioError::new_err(format!("{}: {key}: {message}", self.inner.path.display()))
            })?;
            parsed.push((key, value));
        }
        guarded(|| {
            self.inner
                .with_changes(&parsed)
                .map(Self::new)
                .map_err(|e| ScenarioError::new_err(e.to_string()))
        })
    }

    /// A copy with variant `index` of the sweep file at `sweep` drawn on it, as
    /// `scorbot-sim sweep plan` draws that index on the sweep's own base: the sweep's `[set]`,
    /// then each perturbation from the stream numbered `index` of the sweep's seed, and that
    /// variant's seed. Any index is a variant (also past the sweep's `count`), so a fresh index
    /// per episode is domain randomisation by the sweep's own rules. Raises `ScenarioError`
    /// naming the sweep file and the key (a perturbation this scenario has no number for).
    fn with_sweep_variant(&self, sweep: PathBuf, index: usize) -> PyResult<Self> {
        guarded(|| {
            let spec =
                SweepSpec::load(&sweep).map_err(|e| ScenarioError::new_err(e.to_string()))?;
            variant_on(&spec, &sweep, &self.inner, index)
                .map(Self::new)
                .map_err(|e| ScenarioError::new_err(e.to_string()))
        })
    }

    /// The whole scenario as a TOML file would hold it, defaults filled in.
    fn to_toml(&self) -> String {
        toml::to_string(&self.inner.spec).unwrap_or_default()
    }

    /// Pickles as its file's path and its whole text ([`Self::to_toml`]); unpickling
    /// validates that text again as from that path (relative paths in it resolve as before),
    /// so a scenario crosses to another process (a process pool, an `AsyncVectorEnv` with
    /// `spawn` or `forkserver`) as itself.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (PathBuf, String))> {
        let from_toml = py.get_type::<Self>().getattr("_from_toml")?;
        Ok((from_toml, (self.inner.path.clone(), self.to_toml())))
    }

    /// The repository's scenario `name` (`fig08_path`, …: the files of `scenarios/`, compiled
    /// into the package when it was built, so they load where the repository is not), its
    /// path `scenarios/<name>.toml`. Raises `ScenarioError` naming the scenarios there are.
    #[staticmethod]
    fn shipped(name: &str) -> PyResult<Self> {
        let Some((_, text)) = SHIPPED.iter().find(|(shipped, _)| *shipped == name) else {
            let names: Vec<&str> = SHIPPED.iter().map(|(name, _)| *name).collect();
            return Err(ScenarioError::new_err(format!(
                "no shipped scenario {name:?}; there are {}",
                names.join(", ")
            )));
        };
        Self::_from_toml(PathBuf::from(format!("scenarios/{name}.toml")), text)
    }

    /// The scenario `text` validated as the file at `path` would be: what unpickling calls.
    #[staticmethod]
    fn _from_toml(path: PathBuf, text: &str) -> PyResult<Self> {
        guarded(|| {
            scorbot_sim::scenario::Scenario::from_toml(&path, text)
                .map(Self::new)
                .map_err(|e| ScenarioError::new_err(e.to_string()))
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, path={:?}, plant={:?})",
            self.inner.name(),
            self.inner.path.display().to_string(),
            self.plant()
        )
    }
}

/// The scenario an argument named `argument` gives: a `Scenario` as it is, or the path of a
/// scenario file (`str` or `os.PathLike`) loaded as `Scenario.load` loads it; anything else
/// is a `TypeError` naming the argument.
pub fn scenario_argument(value: &Bound<'_, PyAny>, argument: &str) -> PyResult<Py<Scenario>> {
    if let Ok(scenario) = value.cast::<Scenario>() {
        return Ok(scenario.clone().unbind());
    }
    let py = value.py();
    let is_path = value.is_instance_of::<PyString>() || value.hasattr("__fspath__")?;
    if !is_path {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "{argument}: expected a Scenario or the path of a scenario file (str or os.PathLike), not {}",
            value.get_type().name()?
        )));
    }
    let path: PathBuf = py
        .import("os")?
        .call_method1("fspath", (value,))?
        .extract()?;
    Py::new(py, Scenario::load(path)?)
}

/// [`scenario_argument`] for the package's own Python classes (the environment, the laws).
#[pyfunction]
#[pyo3(name = "_as_scenario", signature = (value, argument = "scenario"))]
pub fn as_scenario(value: &Bound<'_, PyAny>, argument: &str) -> PyResult<Py<Scenario>> {
    scenario_argument(value, argument)
}

/// A TOML value as the Python value it reads as.
pub fn to_python<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(text) => PyString::new(py, text).into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(x) => PyFloat::new(py, *x).into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        toml::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (key, item) in table {
                dict.set_item(key, to_python(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// A Python value as the TOML value a file would hold, or what it cannot be.
fn from_python(value: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    // bool before int: a Python bool is an int.
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if value.is_instance_of::<PyFloat>() {
        return value
            .extract::<f64>()
            .map(toml::Value::Float)
            .map_err(|e| e.to_string());
    }
    // Python ints, and numpy's (through `__index__`).
    if value.is_instance_of::<PyInt>() || value.hasattr("__index__").unwrap_or(false) {
        return value
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| format!("{value} does not fit a 64-bit integer"));
    }
    if let Ok(text) = value.cast::<PyString>() {
        return Ok(toml::Value::String(text.to_string()));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (key, item) in dict.iter() {
            let key: String = key
                .extract()
                .map_err(|_| format!("a table's key must be a str, not {key}"))?;
            table.insert(key, from_python(&item)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let sequence = value.cast::<PySequence>().map_err(|e| e.to_string())?;
        let items = (0..sequence.len().map_err(|e| e.to_string())?)
            .map(|i| {
                sequence
                    .get_item(i)
                    .map_err(|e| e.to_string())
                    .and_then(|item| from_python(&item))
            })
            .collect::<Result<Vec<_>, _>>()?;
        return Ok(toml::Value::Array(items));
    }
    let kind = value
        .get_type()
        .name()
        .map_or_else(|_| "?".to_owned(), |n| n.to_string());
    Err(format!(
        "{kind} is not a value a scenario holds (a number, str, bool, list or dict)"
    ))
}
