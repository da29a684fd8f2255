//! `ghv_bus_native`: a Python controller's `step(measurement, reference)` hosted by the
//! runtime's own controller node (`ghv_nodes::controller::run_with`). The ports,
//! heartbeats, lockstep waits, real-time deadlines, failsafe and shutdown are the Rust
//! node's; Python runs only the law, once a tick. It reads the `GHV_*` variables the
//! launcher hands an external process (bus-schema/README.md, "External processes"), so a
//! script switches from the pure-Python helper (`ghv_bus.peer.run_controller`) to this one
//! without other changes (`ghv_bus.native.run_controller`, bindings/python/README.md).
//!
//! `step` gets `ghv_bus.messages.Measurement` and `InnerLoopRef` ctypes structures, the
//! same two objects every tick, refilled in place (copy one to keep it past the call) and
//! returns what the pure-Python helper accepts: `(aileron_deg, elevator_deg,
//! rudder_deg, equivalence_ratio[, saturation_flags])` or a `SurfaceCommand`.

use bus_schema::process::Role;
use bus_schema::{health, ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
use controller::law::Controller;
use ghv_flight::scenario::Scenario;
use ghv_nodes::node::{init_tracing, NodeArgs, NodeError};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use std::sync::{Arc, Mutex};

/// The node arguments of the process contract (`bus_schema::process`): the variables the
/// launcher sets, read by the same code as `ghv-node controller`.
fn node_args() -> Result<NodeArgs, String> {
    NodeArgs::from_env(&[Role::Controller, Role::Backup], false, false, 30.0)
        .map_err(|e| format!("{e} (ghv_bus_native hosts controllers only)"))
}

/// The Python law as a [`Controller`]: each step converts the samples to the
/// `ghv_bus.messages` structures, calls `step` under the GIL and reads its answer.
struct PyLaw {
    step: Py<PyAny>,
    /// The `Measurement` and `InnerLoopRef` structures handed to `step`, refilled in place
    /// each tick (no Python call, no allocation), and their buffers' addresses.
    measurement: Py<PyAny>,
    reference: Py<PyAny>,
    measurement_at: usize,
    reference_at: usize,
    surface_command_type: Py<PyAny>,
    status: ControllerStatus,
    /// The first error `step` raised (the node is stopped; `run_controller` raises it).
    error: Arc<Mutex<Option<String>>>,
}

impl PyLaw {
    fn call(
        &self,
        py: Python<'_>,
        m: &Measurement,
        r: &InnerLoopRef,
    ) -> PyResult<(SurfaceCommand, u64)> {
        // SAFETY: each address is the start of a live ctypes structure of exactly that
        // payload's size (checked when it was made; `self` keeps the object alive), and
        // the GIL is held, so no Python code reads it meanwhile.
        unsafe {
            std::ptr::copy_nonoverlapping(
                (m as *const Measurement).cast::<u8>(),
                self.measurement_at as *mut u8,
                std::mem::size_of::<Measurement>(),
            );
            std::ptr::copy_nonoverlapping(
                (r as *const InnerLoopRef).cast::<u8>(),
                self.reference_at as *mut u8,
                std::mem::size_of::<InnerLoopRef>(),
            );
        }
        let out = self.step.call1(
            py,
            (self.measurement.clone_ref(py), self.reference.clone_ref(py)),
        )?;
        let out = out.bind(py);
        let st = self.surface_command_type.bind(py);
        if out.is_instance(st)? {
            let f = |n: &str| -> PyResult<f64> { out.getattr(n)?.extract() };
            let mut c = SurfaceCommand::mixed(
                m.source_seq,
                f("aileron_deg")?,
                f("elevator_deg")?,
                f("rudder_deg")?,
                f("equivalence_ratio")?,
            );
            c.left_elevon_deg = f("left_elevon_deg")?;
            c.right_elevon_deg = f("right_elevon_deg")?;
            return Ok((c, 0));
        }
        // A tuple is read in place (no allocation on this side of the call); anything else
        // iterable goes through `tuple(...)` first.
        let values = match out.downcast::<PyTuple>() {
            Ok(t) => t.clone(),
            Err(_) => py
                .get_type::<PyTuple>()
                .call1((out,))
                .and_then(|t| Ok(t.downcast_into::<PyTuple>()?))
                .map_err(|_| {
                    PyTypeError::new_err(
                        "step must return a tuple of 4 or 5 values or a SurfaceCommand",
                    )
                })?,
        };
        let n = values.len();
        if n != 4 && n != 5 {
            return Err(PyTypeError::new_err(format!(
                "step returned {n} values; expected 4 or 5"
            )));
        }
        let v = |i: usize| -> PyResult<f64> { values.get_item(i)?.extract() };
        let sat = if n == 5 {
            values.get_item(4)?.extract::<u64>()?
        } else {
            0
        };
        Ok((
            SurfaceCommand::mixed(m.source_seq, v(0)?, v(1)?, v(2)?, v(3)?),
            sat,
        ))
    }
}

impl Controller for PyLaw {
    fn name(&self) -> &'static str {
        "python (ghv_bus_native)"
    }

    fn step(&mut self, m: &Measurement, r: &InnerLoopRef, _dt_s: f64) -> SurfaceCommand {
        let answer = Python::with_gil(|py| {
            self.call(py, m, r).map_err(|e| {
                let where_ = e
                    .traceback(py)
                    .and_then(|t| t.format().ok())
                    .and_then(|t| t.lines().rev().nth(1).map(|l| format!(" ({})", l.trim())))
                    .unwrap_or_default();
                format!("step raised {e}{where_}")
            })
        });
        let (mut c, sat, ok) = match answer {
            Ok((c, sat)) => (c, sat, true),
            Err(e) => {
                // A law that fails flies no more: a non-finite command and a FAILED health
                // make the plant's arbiter drop it at once, and the node stops.
                if let Ok(mut g) = self.error.lock() {
                    g.get_or_insert(e);
                }
                ghv_sys::request_stop();
                let nan = f64::NAN;
                (
                    SurfaceCommand::mixed(m.source_seq, nan, nan, nan, nan),
                    0,
                    false,
                )
            }
        };
        c.seq = m.seq;
        c.sim_time_ns = m.sim_time_ns;
        let s = &mut self.status;
        s.seq = m.seq;
        s.sim_time_ns = m.sim_time_ns;
        s.plant_seq = m.source_seq;
        s.sched_mach = m.mach;
        s.sched_weight_lb = m.weight_lb;
        s.sched_alt_ft = m.alt_ft;
        s.sched_index = u64::MAX;
        s.saturation_flags = sat;
        s.health = if ok && c.inputs_finite() {
            health::OK
        } else {
            health::FAILED
        };
        c
    }

    fn status(&self) -> ControllerStatus {
        self.status
    }
}

/// Flies `step` as the controller of the run that started this process; returns when
/// the flight ends (raises `ValueError` for a bad `GHV_*` environment, `RuntimeError` with
/// the node's one-line error, or `KeyboardInterrupt` when stopped by SIGINT/SIGTERM).
#[pyfunction]
fn run_controller(py: Python<'_>, step: Py<PyAny>) -> PyResult<()> {
    // A bad environment is a ValueError (the helpers' exit status 2), the rest RuntimeError.
    let args = node_args().map_err(PyValueError::new_err)?;
    let messages = py.import("ghv_bus.messages")?;
    let ctypes = py.import("ctypes")?;
    // A structure of `name`, checked to have the compiled payload's size, and its address.
    let structure = |name: &str, size: usize| -> PyResult<(Py<PyAny>, usize)> {
        let obj = messages.getattr(name)?.call0()?;
        let n: usize = ctypes.call_method1("sizeof", (&obj,))?.extract()?;
        if n != size {
            return Err(PyRuntimeError::new_err(format!(
                "ghv_bus.messages.{name} is {n} bytes, the runtime's is {size}: bindings and module are from different builds"
            )));
        }
        let at: usize = ctypes.call_method1("addressof", (&obj,))?.extract()?;
        Ok((obj.unbind(), at))
    };
    let (measurement, measurement_at) =
        structure("Measurement", std::mem::size_of::<Measurement>())?;
    let (reference, reference_at) = structure("InnerLoopRef", std::mem::size_of::<InnerLoopRef>())?;
    let surface_command_type = messages.getattr("SurfaceCommand")?.unbind();
    init_tracing();
    ghv_sys::install_stop_signals()
        .map_err(|e| PyRuntimeError::new_err(format!("installing signal handlers: {e}")))?;
    let error = Arc::new(Mutex::new(None));
    let law_error = error.clone();
    let result = py.allow_threads(move || {
        ghv_nodes::controller::run_with(&args, move |_: &Scenario, _| {
            Ok(Box::new(PyLaw {
                step,
                measurement,
                reference,
                measurement_at,
                reference_at,
                surface_command_type,
                status: ControllerStatus::default(),
                error: law_error,
            }) as Box<dyn Controller>)
        })
    });
    if let Some(e) = error.lock().ok().and_then(|mut g| g.take()) {
        return Err(PyRuntimeError::new_err(e));
    }
    match result {
        Ok(()) => Ok(()),
        Err(NodeError::Interrupted) => Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "stopped by signal",
        )),
        Err(e) => Err(PyRuntimeError::new_err(e.to_string())),
    }
}

/// The module.
#[pymodule]
fn ghv_bus_native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SCHEMA_VERSION", bus_schema::SCHEMA_VERSION)?;
    m.add_function(wrap_pyfunction!(run_controller, m)?)
}
