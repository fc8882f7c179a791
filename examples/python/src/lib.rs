//! The native module of the `hinged_quad` Python package (PyO3, abi3): vehicles and their
//! models, every allocator by name (batched over numpy arrays, the GIL released), the
//! flight states, the simulator, comparisons and campaigns. The Python package
//! (`python/hinged_quad`) wraps it with typed results, Hypothesis strategies, MuJoCo and
//! Dask helpers.

mod allocator;
mod comparison;
mod convert;
mod errors;
mod flight;
mod rust;
mod simulation;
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
    m.add_class::<flight::PyVehicleState>()?;
    m.add_class::<flight::PySetpoint>()?;
    m.add_class::<flight::PyControlOutput>()?;
    m.add_class::<flight::PyFlightContext>()?;
    m.add_class::<flight::PyFlightState>()?;
    m.add_class::<simulation::PySimulator>()?;
    m.add_class::<simulation::PyScenario>()?;
    m.add_function(wrap_pyfunction!(simulation::stop_angles_of, m)?)?;
    m.add_function(wrap_pyfunction!(comparison::compare, m)?)?;
    m.add_class::<comparison::PyCampaign>()?;
    m.add_class::<comparison::PyCampaignResult>()?;
    m.add_function(wrap_pyfunction!(comparison::run_campaign, m)?)?;
    m.add_function(wrap_pyfunction!(comparison::merge_campaigns, m)?)?;
    Ok(())
}
