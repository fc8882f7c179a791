//! The native module of the `hinged_quad` Python package (PyO3, abi3): vehicles and their
//! models, every allocator by name (batched over numpy arrays, the GIL released), the
//! flight states, the simulator, comparisons and campaigns. The Python package
//! (`python/hinged_quad`) wraps it with typed results, Hypothesis strategies, MuJoCo and
//! Dask helpers.

mod allocator;
mod convert;
mod errors;
mod rust;
mod vehicle;

use pyo3::prelude::*;

#[pymodule]
fn _hinged_quad(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<vehicle::PyVehicle>()?;
    m.add_class::<vehicle::PyModel>()?;
    m.add_class::<vehicle::PyConfigurationModel>()?;
    m.add_function(wrap_pyfunction!(vehicle::check_certificate, m)?)?;
    m.add_class::<allocator::PyAllocator>()?;
    m.add_class::<allocator::PyProblem>()?;
    allocator::add_names(m)?;
    Ok(())
}
