//! ficl-py: the extension module `ficl._ficl` behind the `ficl` Python package (`python/`).
//!
//! Three thin bindings, each a `#[pyclass]` over a ficl crate, and no logic of their own beyond
//! checking what Python hands them:
//!
//! - [`env::VecEnvCore`]: N drone environments with forest cameras on ficl-core's `VecEnv`
//!   (the gymnasium `VectorEnv`, the single `Env` and the SB3 `VecEnv` of `python/ficl/` wrap
//!   it); every step releases the GIL and returns fresh numpy arrays.
//! - [`teacher::Teacher`]: any ficl-core teacher, built from the same `[curriculum]` and
//!   `[teacher]` tables as `ficl teacher replay`.
//! - [`tensorboard::SummaryWriter`]: ficl-tensorboard's event-file writer.
//! - [`config`]: the config tables Python passes (TOML text or a dict's JSON) into the crates'
//!   config structs.
//!
//! `python/ficl/_ficl.pyi` holds this module's type stubs (checked against it by
//! `python/tests/test_stubs.py`).
//!
//! Bad input (shapes, dtypes, non-finite actions, unknown names, out-of-range sizes) is checked
//! here, before anything is stepped, and raised as `ValueError`/`TypeError` with the field named:
//! a Rust panic would surface as `PanicException`, and the whole point is that it never does.
//! The pyclasses hold their Rust state behind a `Mutex` (Python objects may be shared between
//! threads, so they must be `Sync`; the environments and teachers are only `Send`).
//!
//! This crate does not depend on the learner (burn) or the experiment crate, so `pip install`
//! compiles only the scenario, the renderer and the teachers.

use pyo3::prelude::*;

pub mod config;
pub mod env;
pub mod teacher;
pub mod tensorboard;

/// The `ficl._ficl` module.
#[pymodule]
fn _ficl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<env::VecEnvCore>()?;
    m.add_class::<teacher::Teacher>()?;
    m.add_class::<tensorboard::SummaryWriter>()?;
    m.add("STATE_LEN", ficl_drone::OBS_LEN)?;
    m.add("ACTION_LEN", ficl_drone::ACTION_LEN)?;
    m.add("MAX_IMAGE_SIZE", env::MAX_IMAGE_SIZE)?;
    m.add("MAX_ENVS", env::MAX_ENVS)?;
    m.add("DEPTH_FAR", ficl_drone::DEPTH_FAR)?;
    let classes = pyo3::types::PyDict::new(m.py());
    for (id, name) in ficl_drone::SEGMENTATION_CLASSES {
        classes.set_item(name, id)?;
    }
    m.add("SEGMENTATION_CLASSES", classes)?;
    let scenarios = pyo3::types::PyDict::new(m.py());
    for p in ficl_drone::presets::SCENARIOS {
        scenarios.set_item(p.name, p.about)?;
    }
    m.add("SCENARIOS", scenarios)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
