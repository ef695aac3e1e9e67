//! `Measurement`: one reading of the arm, as the controller's hardware interface gives it,
//! with its vectors as numpy arrays.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use scorbot_sim::controller;

/// One reading of the arm, taken at the start of a control period (the Rust
/// `scorbot_control::Measurement`). Frames: T, the task frame (the workpiece plane is its xy
/// plane, z up out of the workpiece); S, the force/torque sensor's frame.
#[pyclass(module = "scorbot_sim", frozen)]
#[derive(Clone, Copy)]
pub struct Measurement {
    pub inner: controller::Measurement,
}

fn array3<'py>(py: Python<'py>, v: [f64; 3]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, &v)
}

#[pymethods]
impl Measurement {
    /// Time stamp of the reading, s; increases every period.
    #[getter]
    fn time_s(&self) -> f64 {
        self.inner.time_s
    }

    /// The tool centre C in T, m: shape (3,).
    #[getter]
    fn tool_centre_t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array3(py, self.inner.tool_centre_t.coords.into())
    }

    /// The sensor's force in T, N: shape (3,). In steady contact, after tare, the force the
    /// wall exerts on the tool: it points from the wall into the pocket.
    #[getter]
    fn force_t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array3(py, self.inner.force_t().into())
    }

    /// The sensor's force in S, N: shape (3,).
    #[getter]
    fn force_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array3(py, self.inner.wrench_s.force.into())
    }

    /// The sensor's torque in S about S's origin, N·m: shape (3,).
    #[getter]
    fn torque_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array3(py, self.inner.wrench_s.torque.into())
    }

    /// The pose X_TS of the sensor frame in T as a homogeneous matrix, m: shape (4, 4); it
    /// maps points in S to points in T.
    #[getter]
    fn pose_t_s<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self.inner.pose_t_s.to_homogeneous();
        // nalgebra stores by column: the transpose's storage is the rows in order.
        PyArray1::from_slice(py, m.transpose().as_slice()).reshape([4, 4])
    }

    fn __repr__(&self) -> String {
        let c = self.inner.tool_centre_t;
        let f = self.inner.force_t();
        format!(
            "Measurement(time_s={}, tool_centre_t=[{}, {}, {}], force_t=[{}, {}, {}])",
            self.inner.time_s, c.x, c.y, c.z, f.x, f.y, f.z
        )
    }
}
