//! `Allocator` (every method by name, batched over `n` requests with the GIL released) and
//! `Problem` (one configuration's allocation data, the request generators of
//! `hinged_quad::testing` and its invariant checkers, for allocators written in Python).

use nalgebra::{Vector3, Vector4};
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, matrix4, vector};
use crate::errors;
use crate::rust::{
    check_finite, check_folding_bounds_with, check_thrust_bounds, method, request_for, Allocation,
    AllocationProblem, AllocationSettings, Allocator, AnyAllocator, ArmSet, Configuration,
    ConstraintSet, FoldingBoundSettings, FoldingOffsets, Method, QpSettings, RequestKind, Status,
    Termination, VehicleModel,
};
use crate::vehicle::PyVehicle;
use hinged_quad::scalar::{c as cast, to_f64, Real};
use hinged_quad::FoldingBounds;

/// The termination labels in code order (`Allocation.termination_code`).
pub const TERMINATIONS: [Termination; 7] = [
    Termination::ClosedForm,
    Termination::Optimal,
    Termination::IterationLimit,
    Termination::MarginsUnreachable,
    Termination::Inaccurate,
    Termination::SolverFailed,
    Termination::NotRun,
];

/// The status labels in code order (`Allocation.status_code`).
pub const STATUSES: [&str; 3] = ["exact", "reduced", "non_finite_request"];

fn termination_code(t: Termination) -> u8 {
    TERMINATIONS.iter().position(|x| *x == t).unwrap_or(0) as u8
}

/// The float columns of a batch, in one block of `F64_PER_ROW · n` numbers: `thrusts`,
/// `raw_thrusts`, `achieved`, `shortfall` (each `4n`, row-major) and `holding_shortfall`
/// (`n`). One allocation instead of five: the allocator keeps one large block in its heap
/// from call to call, where five blocks of a few MB each are mapped and faulted in afresh
/// (3508 page faults per call of 10^5 requests, 60 % of its cost).
const F64_PER_ROW: usize = 17;

/// The columns of a batch of allocations, filled request by request.
struct Columns {
    n: usize,
    /// Rows written so far.
    rows: usize,
    f64s: Vec<f64>,
    status: Vec<u8>,
    reduced: Vec<u8>,
    termination: Vec<u8>,
    iterations: Vec<u16>,
    active: Vec<u16>,
    folding_violated: Vec<u8>,
    clipped: Vec<u8>,
    margin_relaxed: bool,
}

fn arm_bits(s: ArmSet) -> u8 {
    (0..4).fold(0, |b, i| b | (u8::from(s.contains(i)) << i))
}

impl Columns {
    fn with_capacity(n: usize) -> Self {
        Columns {
            n,
            rows: 0,
            f64s: Vec::with_capacity(F64_PER_ROW * n),
            status: Vec::with_capacity(n),
            reduced: Vec::with_capacity(n),
            termination: Vec::with_capacity(n),
            iterations: Vec::with_capacity(n),
            active: Vec::with_capacity(n),
            folding_violated: Vec::with_capacity(n),
            clipped: Vec::with_capacity(n),
            margin_relaxed: false,
        }
    }

    /// Writes row `k` of the float block (its 17 numbers; the block's length stays 0 until
    /// [`Columns::float_block`]).
    fn write_floats(&mut self, k: usize, four: [[f64; 4]; 4], holding: f64) {
        let n = self.n;
        let spare = self.f64s.spare_capacity_mut();
        for (j, x) in four.iter().enumerate() {
            for (i, v) in x.iter().enumerate() {
                spare[j * 4 * n + 4 * k + i].write(*v);
            }
        }
        spare[16 * n + k].write(holding);
    }

    fn push<T: Real>(&mut self, a: &Allocation<T>) {
        let f = |x: &Vector4<T>| [to_f64(x[0]), to_f64(x[1]), to_f64(x[2]), to_f64(x[3])];
        let k = self.rows;
        if k >= self.n {
            return;
        }
        self.write_floats(
            k,
            [
                f(&a.thrusts),
                f(&a.raw_thrusts),
                f(&a.achieved),
                f(&a.shortfall),
            ],
            to_f64(a.holding_shortfall),
        );
        self.rows += 1;
        let (code, axes) = match a.status {
            Status::Exact => (0, 0),
            Status::Reduced { axes } => (
                1,
                (0..4).fold(0u8, |b, k| b | (u8::from(axes.contains(k)) << k)),
            ),
            Status::NonFiniteRequest => (2, 0),
        };
        self.status.push(code);
        self.reduced.push(axes);
        self.termination.push(termination_code(a.termination));
        self.iterations.push(a.iterations);
        let active =
            (0..ConstraintSet::COUNT).fold(0u16, |b, k| b | (u16::from(a.active.contains(k)) << k));
        self.active.push(active);
        self.folding_violated.push(arm_bits(a.folding_violated));
        self.clipped.push(arm_bits(a.clipped()));
        self.margin_relaxed |= a.margin_relaxed;
    }

    /// The float block, every number written (rows never pushed are zero).
    fn float_block(&mut self) -> Vec<f64> {
        for k in self.rows..self.n {
            self.write_floats(k, [[0.0; 4]; 4], 0.0);
        }
        self.rows = self.n;
        let mut block = std::mem::take(&mut self.f64s);
        // SAFETY: rows 0..n were written by `write_floats`, which writes all 17n slots of the
        // capacity reserved in `with_capacity` (4n for each of the four vectors, n for the
        // holding shortfall), and `f64` needs no drop.
        unsafe { block.set_len(F64_PER_ROW * self.n) };
        block
    }

    /// The columns as numpy arrays in a dict (the Python `Allocation` wraps it); the float
    /// columns are contiguous views of one array.
    fn into_dict(mut self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let n = self.n;
        let block = PyArray1::from_vec(py, self.float_block()).into_any();
        let part = |j: usize, width: usize| -> PyResult<Bound<'_, PyAny>> {
            let start = j * 4 * n;
            let view = block.get_item(pyo3::types::PySlice::new(
                py,
                start as isize,
                (start + width * n) as isize,
                1,
            ))?;
            if width == 1 {
                Ok(view)
            } else {
                view.call_method1("reshape", ((n, width),))
            }
        };
        let d = PyDict::new(py);
        d.set_item("thrusts", part(0, 4)?)?;
        d.set_item("raw_thrusts", part(1, 4)?)?;
        d.set_item("achieved", part(2, 4)?)?;
        d.set_item("shortfall", part(3, 4)?)?;
        d.set_item("holding_shortfall", part(4, 1)?)?;
        d.set_item("status_code", PyArray1::from_vec(py, self.status))?;
        d.set_item("reduced_mask", PyArray1::from_vec(py, self.reduced))?;
        d.set_item("termination_code", PyArray1::from_vec(py, self.termination))?;
        d.set_item("iterations", PyArray1::from_vec(py, self.iterations))?;
        d.set_item("active_mask", PyArray1::from_vec(py, self.active))?;
        d.set_item(
            "folding_violated_mask",
            PyArray1::from_vec(py, self.folding_violated),
        )?;
        d.set_item("clipped_mask", PyArray1::from_vec(py, self.clipped))?;
        d.set_item("margin_relaxed", self.margin_relaxed)?;
        Ok(d)
    }
}

/// The columns as a `hinged_quad.Allocation`.
fn wrap<'py>(py: Python<'py>, columns: Bound<'py, PyDict>) -> PyResult<Bound<'py, PyAny>> {
    py.import("hinged_quad._allocation")?
        .getattr("Allocation")?
        .call1((columns,))
}

/// `(n, width)` float64 rows of an array-like (`(width,)` is one row), without a copy when
/// it is already a float64 array.
fn batch<'py>(
    py: Python<'py>,
    what: &str,
    x: &Bound<'py, PyAny>,
    width: usize,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let np = py.import("numpy")?;
    let a = np.call_method1("asarray", (x, "float64"))?;
    let a = match a.getattr("ndim")?.extract::<usize>()? {
        1 => a.call_method1("reshape", ((1usize, -1i64),))?,
        _ => a,
    };
    let arr: PyReadonlyArray2<'py, f64> = a.extract().map_err(|_| {
        PyValueError::new_err(format!("{what}: expected shape ({width},) or (n, {width})"))
    })?;
    if arr.shape()[1] != width {
        return Err(PyValueError::new_err(format!(
            "{what}: expected shape ({width},) or (n, {width}), got {:?}",
            arr.shape()
        )));
    }
    Ok(arr)
}

/// The optional per-call inputs of a batch: body rates (for `c(ω)`), explicit offsets `c`,
/// the held arms.
struct CallInputs<'a> {
    omega: Option<numpy::ndarray::ArrayView2<'a, f64>>,
    offsets: Option<numpy::ndarray::ArrayView2<'a, f64>>,
    held: ArmSet,
}

impl CallInputs<'_> {
    /// The folding offsets of call `k`: `c(ω_k)` (zero without `omega`) plus `offsets_k`.
    fn offsets<T: Real>(&self, k: usize, bounds: &FoldingBounds<T>) -> FoldingOffsets<T> {
        let mut c = match &self.omega {
            Some(w) => bounds.offsets(&Vector3::new(
                cast(w[(k, 0)]),
                cast(w[(k, 1)]),
                cast(w[(k, 2)]),
            )),
            None => Vector4::zeros(),
        };
        if let Some(o) = &self.offsets {
            for i in 0..4 {
                c[i] += cast::<T>(o[(k, i)]);
            }
        }
        FoldingOffsets {
            offsets: c,
            held: self.held,
        }
    }
}

/// Answers every request in order (a warm start carries from one to the next, as in a
/// control loop): the request line of `hinged-quad allocate` with its `"omega"`.
fn allocate_all<T: Real>(
    alloc: &mut dyn Allocator<T>,
    bounds: &FoldingBounds<T>,
    requests: numpy::ndarray::ArrayView2<'_, f64>,
    inputs: &CallInputs<'_>,
) -> Columns {
    let n = requests.nrows();
    let mut out = Columns::with_capacity(n);
    for (k, r) in requests.rows().into_iter().enumerate() {
        let v = Vector4::new(cast::<T>(r[0]), cast(r[1]), cast(r[2]), cast(r[3]));
        let offsets = inputs.offsets(k, bounds);
        out.push(&alloc.allocate_with(&v, &offsets));
    }
    out
}

/// Per-call median and 99th percentile and the best whole pass's mean, ns
/// ([`PyAllocator::time_calls`]).
fn time_calls<T: Real>(
    alloc: &mut dyn Allocator<T>,
    requests: &[Vector4<T>],
    repeats: usize,
) -> (f64, f64, f64) {
    use std::hint::black_box;
    use std::time::Instant;
    for v in requests {
        black_box(alloc.allocate(black_box(v)));
    }
    let mut ns = Vec::with_capacity(requests.len() * repeats);
    for _ in 0..repeats {
        for v in requests {
            let t = Instant::now();
            let out = alloc.allocate(black_box(v));
            ns.push(t.elapsed().as_nanos() as f64);
            black_box(out);
        }
    }
    let mut mean = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        for v in requests {
            black_box(alloc.allocate(black_box(v)));
        }
        mean = mean.min(t.elapsed().as_nanos() as f64 / requests.len().max(1) as f64);
    }
    ns.sort_by(f64::total_cmp);
    let at = |q: f64| {
        ns.get(((ns.len() - 1) as f64 * q).round() as usize)
            .copied()
            .unwrap_or(0.0)
    };
    (at(0.5), at(0.99), mean)
}

/// The allocator in the arithmetic it runs in.
// One per Python `Allocator`, behind its mutex: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum Engine {
    /// Any method in `f64` (the `f32` active set behind the `f64` interface included).
    F64(Box<dyn Allocator<f64> + Send>, FoldingBounds<f64>),
    /// A flight allocator in `f32` throughout (`hinged-quad allocate --f32`).
    F32(AnyAllocator<f32>, FoldingBounds<f32>),
}

/// Settings shared by `Allocator` and `Problem`.
struct Setup {
    vehicle: crate::rust::Vehicle,
    model: VehicleModel<f64>,
    configuration: Configuration,
    settings: AllocationSettings<f64>,
    problem: AllocationProblem<f64>,
}

impl Setup {
    fn new(
        py: Python<'_>,
        configuration: &str,
        vehicle: Option<&PyVehicle>,
        bounds: &str,
        settings: AllocationSettings<f64>,
    ) -> PyResult<Self> {
        let configuration = convert::configuration(configuration)?;
        let vehicle = PyVehicle::or_experimental(vehicle);
        let model = VehicleModel::with_settings(vehicle.params, convert::bounds(bounds)?)
            .map_err(|e| errors::model(py, &e))?;
        let problem = AllocationProblem::new(&model, configuration, &settings)
            .map_err(|e| errors::allocation(py, &e))?;
        Ok(Setup {
            vehicle,
            model,
            configuration,
            settings,
            problem,
        })
    }

    fn folding_bounds(&self) -> FoldingBounds<f64> {
        match self.model.configuration(self.configuration) {
            Some(m) => m.folding_bounds,
            None => unreachable!("the problem of the configuration exists"),
        }
    }
}

/// An allocator by method name for one configuration of a vehicle: `pinv`,
/// `hierarchical`, `qp-active-set`, `qp-active-set-f32` (the `f32` solver behind the `f64`
/// interface), `qp-clarabel`. `bounds` is the folding-bound model (`exact`, the default of
/// `hinged-quad allocate`, or `paper`); `margin` is δ (N m), `idle_margin` in N; a margin
/// no zero-torque thrusts of the configuration meet raises `ValidationError` (its `field`
/// `allocation.folding_margin` or `allocation.idle_margin`, its `value` the margin) unless
/// `relax_unreachable_margins=True`, which flies it relaxed to 0 and says so in every
/// answer (`Allocation.margin_relaxed`); `weights`
/// `(s_f, s_x, s_y, s_z)`, `regularization` λ and `max_iterations` set the QP (defaults:
/// `QpSettings::recommended`); `f32=True` runs a flight allocator in `f32` throughout (as
/// `allocate --f32`).
#[pyclass(name = "Allocator", module = "hinged_quad", frozen)]
pub struct PyAllocator {
    /// Behind a mutex: a Python object may be shared by threads (free-threaded builds), the
    /// allocator's warm start is not.
    engine: std::sync::Mutex<Engine>,
    setup: Setup,
    method: Method,
    f32: bool,
}

#[pymethods]
impl PyAllocator {
    #[new]
    #[pyo3(signature = (method, configuration, vehicle = None, *, bounds = "exact", margin = 0.0, idle_margin = 0.0, relax_unreachable_margins = false, weights = None, regularization = None, max_iterations = None, f32 = false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        method: &str,
        configuration: &str,
        vehicle: Option<&PyVehicle>,
        bounds: &str,
        margin: f64,
        idle_margin: f64,
        relax_unreachable_margins: bool,
        weights: Option<[f64; 4]>,
        regularization: Option<f64>,
        max_iterations: Option<u16>,
        f32: bool,
    ) -> PyResult<Self> {
        let m = convert::method(method)?;
        let settings = AllocationSettings {
            idle_margin,
            folding_margin: margin,
            relax_unreachable_margins,
        };
        let setup = Setup::new(py, configuration, vehicle, bounds, settings)?;
        let mut qp = QpSettings::<f64>::recommended(setup.configuration);
        if let Some(w) = weights {
            qp.weights = Vector4::from(w);
        }
        if let Some(l) = regularization {
            qp.regularization = l;
        }
        if let Some(k) = max_iterations {
            qp.max_iterations = k;
        }
        qp.validate().map_err(|e| errors::allocation(py, &e))?;
        let alloc_err = |e| errors::allocation(py, &e);
        let engine = if f32 {
            if matches!(m, Method::QpClarabel | Method::QpActiveSetF32) {
                return Err(PyValueError::new_err(format!(
                    "f32=True is not available with {m} (use qp-active-set with f32=True, or qp-active-set-f32)"
                )));
            }
            let model =
                VehicleModel::<f32>::with_settings(setup.model.params.cast(), setup.model.settings)
                    .map_err(|e| errors::model(py, &e))?;
            let settings = AllocationSettings {
                idle_margin: idle_margin as f32,
                folding_margin: margin as f32,
                relax_unreachable_margins,
            };
            let problem = AllocationProblem::new(&model, setup.configuration, &settings)
                .map_err(alloc_err)?;
            let qp32 = QpSettings {
                weights: qp.weights.map(|x| x as f32),
                regularization: qp.regularization as f32,
                reference: qp.reference.map(|x| x as f32),
                max_iterations: qp.max_iterations,
            };
            let bounds = match model.configuration(setup.configuration) {
                Some(c) => c.folding_bounds,
                None => unreachable!("the problem of the configuration exists"),
            };
            Engine::F32(
                AnyAllocator::new(m, problem, qp32).map_err(alloc_err)?,
                bounds,
            )
        } else {
            let a = method::boxed_for(m, setup.problem, &setup.model, &setup.settings, qp)
                .map_err(alloc_err)?;
            Engine::F64(a, setup.folding_bounds())
        };
        Ok(PyAllocator {
            engine: std::sync::Mutex::new(engine),
            setup,
            method: m,
            f32,
        })
    }

    /// Thrusts for `requests` (`(n, 4)` or `(4,)`: `(f_Σ [N], τ_x, τ_y, τ_z [N m, frame B])`),
    /// answered in order (the warm start carries over, as in a control loop), with the GIL
    /// released. `omega` (`(n, 3)`, rad/s, frame B) gives each call the exact bound's
    /// offsets `c(ω)`; `offsets` (`(n, 4)`, N m) adds explicit ones; `held` (four flags)
    /// limits the folding bounds to those arms. Returns an `Allocation` (numpy columns,
    /// one row per request).
    #[pyo3(signature = (requests, omega = None, *, offsets = None, held = None))]
    fn allocate<'py>(
        &self,
        py: Python<'py>,
        requests: &Bound<'py, PyAny>,
        omega: Option<&Bound<'py, PyAny>>,
        offsets: Option<&Bound<'py, PyAny>>,
        held: Option<[bool; 4]>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let req = batch(py, "requests", requests, 4)?;
        let n = req.shape()[0];
        let same_rows = |what: &str, a: &PyReadonlyArray2<'py, f64>| {
            if a.shape()[0] == n {
                Ok(())
            } else {
                Err(PyValueError::new_err(format!(
                    "{what}: {} rows for {n} requests",
                    a.shape()[0]
                )))
            }
        };
        let omega = omega.map(|o| batch(py, "omega", o, 3)).transpose()?;
        let offsets = offsets.map(|o| batch(py, "offsets", o, 4)).transpose()?;
        if let Some(o) = &omega {
            same_rows("omega", o)?;
        }
        if let Some(o) = &offsets {
            same_rows("offsets", o)?;
        }
        let inputs = CallInputs {
            omega: omega.as_ref().map(|o| o.as_array()),
            offsets: offsets.as_ref().map(|o| o.as_array()),
            held: held.map_or(ArmSet::ALL, ArmSet::from_flags),
        };
        let view = req.as_array();
        let engine = &self.engine;
        let columns = py.detach(|| {
            let mut guard = engine.lock().unwrap_or_else(|p| p.into_inner());
            match &mut *guard {
                Engine::F64(a, b) => allocate_all(&mut **a, b, view, &inputs),
                Engine::F32(a, b) => allocate_all(a, b, view, &inputs),
            }
        });
        wrap(py, columns.into_dict(py)?)
    }

    /// Times the same calls in Rust, without Python (the benchmark's matching Rust
    /// measurement, as `cargo bench --bench allocation` times them): after a warm-up pass,
    /// every call timed on its own (`Instant` around one `allocate`, timer overhead
    /// included) over `repeats` passes, and whole passes timed without a timer inside.
    /// Returns `(median_ns, p99_ns, mean_ns)`: the per-call median and 99th percentile, and
    /// the best whole pass's mean per call. The warm start carries through every pass.
    #[pyo3(signature = (requests, repeats = 3))]
    fn time_calls<'py>(
        &self,
        py: Python<'py>,
        requests: &Bound<'py, PyAny>,
        repeats: usize,
    ) -> PyResult<(f64, f64, f64)> {
        let req = batch(py, "requests", requests, 4)?;
        let rows: Vec<Vector4<f64>> = req
            .as_array()
            .rows()
            .into_iter()
            .map(|r| Vector4::new(r[0], r[1], r[2], r[3]))
            .collect();
        let engine = &self.engine;
        Ok(py.detach(|| {
            let mut guard = engine.lock().unwrap_or_else(|p| p.into_inner());
            match &mut *guard {
                Engine::F64(a, _) => time_calls(&mut **a, &rows, repeats.max(1)),
                Engine::F32(a, _) => {
                    let narrow: Vec<Vector4<f32>> =
                        rows.iter().map(|v| v.map(|x| x as f32)).collect();
                    time_calls(a, &narrow, repeats.max(1))
                }
            }
        }))
    }

    /// Forgets the warm start.
    fn reset(&self) {
        let mut guard = self.engine.lock().unwrap_or_else(|p| p.into_inner());
        match &mut *guard {
            Engine::F64(a, _) => a.reset(),
            Engine::F32(a, _) => a.reset(),
        }
    }

    /// The method's name (`qp_active_set`, ...).
    #[getter]
    fn method(&self) -> &'static str {
        self.method.name()
    }

    /// The configuration's name.
    #[getter]
    fn configuration(&self) -> &'static str {
        self.setup.configuration.name()
    }

    /// Whether it computes in `f32` throughout.
    #[getter]
    fn f32(&self) -> bool {
        self.f32
    }

    /// The allocation problem (in `f64`) the answers are measured on.
    #[getter]
    fn problem(&self) -> PyProblem {
        PyProblem {
            setup: Setup {
                vehicle: self.setup.vehicle.clone(),
                model: self.setup.model,
                configuration: self.setup.configuration,
                settings: self.setup.settings,
                problem: self.setup.problem,
            },
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Allocator({:?}, {:?}, bounds={:?}{})",
            self.method.name(),
            self.setup.configuration.name(),
            self.setup.model.settings.name(),
            if self.f32 { ", f32=True" } else { "" }
        )
    }
}

/// One configuration's allocation problem: the thrust box, `M`, `G`, the margins, the reach
/// and the safe thrusts, with the request generators and invariant checkers of the
/// library's `testing` module — what an allocator written in Python is tested with.
#[pyclass(name = "Problem", module = "hinged_quad", frozen)]
pub struct PyProblem {
    setup: Setup,
}

/// The request kinds of `testing::RequestKind`, by name.
const KINDS: [(&str, RequestKind); 4] = [
    ("inside", RequestKind::Inside),
    ("boundary", RequestKind::Boundary),
    ("far_outside", RequestKind::FarOutside),
    ("near_zero", RequestKind::NearZero),
];

impl PyProblem {
    fn call_offsets(
        &self,
        omega: Option<[f64; 3]>,
        offsets: Option<[f64; 4]>,
        held: Option<[bool; 4]>,
    ) -> FoldingOffsets<f64> {
        let mut c = match omega {
            Some(w) => self.setup.folding_bounds().offsets(&Vector3::from(w)),
            None => Vector4::zeros(),
        };
        if let Some(o) = offsets {
            c += Vector4::from(o);
        }
        FoldingOffsets {
            offsets: c,
            held: held.map_or(ArmSet::ALL, ArmSet::from_flags),
        }
    }
}

#[pymethods]
impl PyProblem {
    #[new]
    #[pyo3(signature = (configuration, vehicle = None, *, bounds = "exact", margin = 0.0, idle_margin = 0.0, relax_unreachable_margins = false))]
    fn new(
        py: Python<'_>,
        configuration: &str,
        vehicle: Option<&PyVehicle>,
        bounds: &str,
        margin: f64,
        idle_margin: f64,
        relax_unreachable_margins: bool,
    ) -> PyResult<Self> {
        let settings = AllocationSettings {
            idle_margin,
            folding_margin: margin,
            relax_unreachable_margins,
        };
        Ok(PyProblem {
            setup: Setup::new(py, configuration, vehicle, bounds, settings)?,
        })
    }

    /// The configuration's name.
    #[getter]
    fn configuration(&self) -> &'static str {
        self.setup.configuration.name()
    }

    /// `"exact"` or `"paper"`.
    #[getter]
    fn bounds(&self) -> &'static str {
        self.setup.model.settings.name()
    }

    /// The vehicle.
    #[getter]
    fn vehicle(&self) -> PyVehicle {
        PyVehicle {
            vehicle: self.setup.vehicle.clone(),
        }
    }

    /// The allocator of `method` for this problem (its vehicle, bounds and margins), with
    /// the QP settings of `Allocator`.
    #[pyo3(signature = (method, *, weights = None, regularization = None, max_iterations = None, f32 = false))]
    fn allocator(
        &self,
        py: Python<'_>,
        method: &str,
        weights: Option<[f64; 4]>,
        regularization: Option<f64>,
        max_iterations: Option<u16>,
        f32: bool,
    ) -> PyResult<PyAllocator> {
        let v = PyVehicle {
            vehicle: self.setup.vehicle.clone(),
        };
        let s = &self.setup.settings;
        PyAllocator::new(
            py,
            method,
            self.setup.configuration.name(),
            Some(&v),
            self.setup.model.settings.name(),
            s.folding_margin,
            s.idle_margin,
            s.relax_unreachable_margins,
            weights,
            regularization,
            max_iterations,
            f32,
        )
    }

    /// `M` (4×4).
    #[getter(M)]
    fn mixer<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix4(py, &self.setup.problem.mixer)
    }

    /// `G` (4×4); zero rows for a problem without folding bounds.
    #[getter(G)]
    fn folding<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix4(py, &self.setup.problem.folding)
    }

    /// The per-propeller bounds in effect (lower, upper), N.
    #[getter]
    fn thrust_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let b = &self.setup.problem.bounds;
        (
            vector(py, b.lower.as_slice()),
            vector(py, b.upper.as_slice()),
        )
    }

    /// δ in effect, N m (0 when the requested margin was relaxed).
    #[getter]
    fn folding_margin(&self) -> f64 {
        self.setup.problem.folding_margin
    }

    /// The requested δ or idle margin could not be met at zero torque and was relaxed to 0.
    #[getter]
    fn margin_relaxed(&self) -> bool {
        self.setup.problem.margin_relaxed
    }

    /// Whether `f_Σ` is commanded (false with four arms folded: there the request's first
    /// component is the collective `Σ u`).
    #[getter]
    fn thrust_commanded(&self) -> bool {
        self.setup.problem.thrust_commanded
    }

    /// The reach per command coordinate (see `ConfigurationModel.reach`).
    #[getter]
    fn reach<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.setup.problem.reach.as_slice())
    }

    /// Feasible zero-torque thrusts.
    #[getter]
    fn safe_thrusts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.setup.problem.safe_thrusts.as_slice())
    }

    /// `c(ω)` of this configuration (N m) at body rate `omega` (rad/s, frame B).
    fn c<'py>(&self, py: Python<'py>, omega: [f64; 3]) -> Bound<'py, PyArray1<f64>> {
        let c = self.setup.folding_bounds().offsets(&Vector3::from(omega));
        vector(py, c.as_slice())
    }

    /// The benchmark's request sequences (`testing::benchmark_requests`, the ones
    /// `cargo bench --bench allocation` times): `per_kind` each of `hover`, `aggressive`,
    /// `saturated`, `infeasible`, as `(kind, (per_kind, 4) array)` pairs.
    fn benchmark_requests<'py>(
        &self,
        py: Python<'py>,
        per_kind: usize,
    ) -> Vec<(&'static str, Bound<'py, PyArray2<f64>>)> {
        let p = &self.setup.problem;
        let weight = self.setup.model.params.gravity
            * self
                .setup
                .model
                .configuration(self.setup.configuration)
                .map_or(0.0, |c| c.geometry.total_mass);
        crate::rust::benchmark_requests(p, weight, per_kind)
            .into_iter()
            .map(|(kind, v)| {
                let flat: Vec<f64> = v.iter().flat_map(|r| [r[0], r[1], r[2], r[3]]).collect();
                (kind, convert::vec_to_2d(py, flat, 4))
            })
            .collect()
    }

    /// A request of `kind` (`inside`, `boundary`, `far_outside`, `near_zero`) built from
    /// nine numbers in `[0, 1)`: `testing::request_for`, the generator of the library's
    /// property tests.
    fn request_for<'py>(
        &self,
        py: Python<'py>,
        kind: &str,
        unit: [f64; 9],
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let k = KINDS
            .iter()
            .find(|(name, _)| *name == kind)
            .map(|(_, k)| *k)
            .ok_or_else(|| errors::unknown_name("request kind", kind, &KINDS.map(|(n, _)| n)))?;
        if unit.iter().any(|u| !(0.0..1.0).contains(u)) {
            return Err(PyValueError::new_err("unit: nine numbers in [0, 1)"));
        }
        Ok(vector(
            py,
            request_for(&self.setup.problem, k, &unit).as_slice(),
        ))
    }

    /// The invariants of `testing` on an answer to `request`: the method's `raw_thrusts`
    /// (before any projection onto the box) within `raw_tol` (N) of the box, the folding
    /// bounds `G_i u ≥ c_i + δ` of the held arms to `fold_tol` (N m) on them, the final
    /// `thrusts` (default: `raw_thrusts` projected onto the box) exactly in the box, every
    /// number finite. `omega` / `offsets` / `held` give the call's offsets as for
    /// `Allocator.allocate`. Returns `None`, or the first violation in words.
    #[pyo3(signature = (request, raw_thrusts, thrusts = None, *, omega = None, offsets = None, held = None, raw_tol = 1e-9, fold_tol = 1e-9))]
    #[allow(clippy::too_many_arguments)]
    fn check(
        &self,
        request: [f64; 4],
        raw_thrusts: [f64; 4],
        thrusts: Option<[f64; 4]>,
        omega: Option<[f64; 3]>,
        offsets: Option<[f64; 4]>,
        held: Option<[bool; 4]>,
        raw_tol: f64,
        fold_tol: f64,
    ) -> Option<String> {
        let p = &self.setup.problem;
        let offsets = self.call_offsets(omega, offsets, held);
        let call = p.call_bounds(&offsets);
        let mut a = p.finish(
            &Vector4::from(request),
            Vector4::from(raw_thrusts),
            &call,
            0,
            Termination::ClosedForm,
        );
        if let Some(u) = thrusts {
            a.thrusts = Vector4::from(u);
        }
        check_finite(&a)
            .and_then(|_| check_thrust_bounds(p, &a, raw_tol))
            .and_then(|_| check_folding_bounds_with(p, &offsets, &a, fold_tol))
            .err()
    }

    /// The answer `raw_thrusts` to `request` measured on this problem as the library's
    /// allocators measure theirs (`AllocationProblem::finish`): the thrusts projected onto
    /// the box, `M u`, the shortfall, the status, the active rows, the holding shortfall.
    #[pyo3(signature = (request, raw_thrusts, *, omega = None, offsets = None, held = None))]
    fn finish<'py>(
        &self,
        py: Python<'py>,
        request: [f64; 4],
        raw_thrusts: [f64; 4],
        omega: Option<[f64; 3]>,
        offsets: Option<[f64; 4]>,
        held: Option<[bool; 4]>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.setup.problem;
        let call = p.call_bounds(&self.call_offsets(omega, offsets, held));
        let a = p.finish(
            &Vector4::from(request),
            Vector4::from(raw_thrusts),
            &call,
            0,
            Termination::ClosedForm,
        );
        let mut c = Columns::with_capacity(1);
        c.push(&a);
        c.into_dict(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "Problem({:?}, bounds={:?}, margin={}, idle_margin={})",
            self.setup.configuration.name(),
            self.setup.model.settings.name(),
            self.setup.settings.folding_margin,
            self.setup.settings.idle_margin
        )
    }
}

/// Names for the Python side: the termination labels, statuses, constraint rows, axes.
pub fn add_names(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("TERMINATIONS", TERMINATIONS.map(|t| t.label()).to_vec())?;
    m.add("STATUSES", STATUSES.to_vec())?;
    m.add(
        "CONSTRAINTS",
        (0..ConstraintSet::COUNT)
            .map(ConstraintSet::name)
            .collect::<Vec<_>>(),
    )?;
    m.add("AXES", hinged_quad::allocation::AxisSet::NAMES.to_vec())?;
    m.add("METHODS", Method::ALL.map(|m| m.name()).to_vec())?;
    m.add(
        "CONFIGURATIONS",
        Configuration::ALL.map(|c| c.name()).to_vec(),
    )?;
    m.add(
        "BOUNDS",
        [
            FoldingBoundSettings::EXACT.name(),
            FoldingBoundSettings::PAPER.name(),
        ]
        .to_vec(),
    )?;
    Ok(())
}
