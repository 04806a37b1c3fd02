//! # firefront-py: the Rust core of the `firefront` Python package
//!
//! A PyO3 extension module, `firefront._firefront`, over the simulator crate and the
//! deployed part of the learner crate (`firefront-learn` without its `torch` feature: no
//! libtorch). It holds no
//! Python-facing API conventions itself: the PettingZoo and Gymnasium classes are thin Python
//! wrappers (in `python/firefront/`) around the types here, because a `#[pyclass]` cannot
//! subclass a Python class.
//!
//! | item | what |
//! |---|---|
//! | [`config`] | keyword-argument overrides (as JSON, a scenario file's text among them) → a validated `EnvConfig` |
//! | [`simulator::Simulator`] | one environment: reset, step, observe, state, RGB frame |
//! | [`batch::Batch`] | many environments stepped in parallel in Rust (`EnvBatch`) |
//! | [`policy::RustPolicy`], `policy::evaluate` | trained models (native network, no libtorch) and the baselines acting in Rust; Table 5's protocol |
//! | `gif::write_gif` | RGB frames as an animated GIF |
//! | [`rollout`] | whole episodes and benchmarks run in Rust alone, as references for tests |
//! | `TRAIN_SEEDS`, `VALIDATION_SEEDS`, `TEST_SEEDS` | the episode seed ranges of `firefront_sim::seeds`, as Python `range`s |
//!
//! Observations are written straight into NumPy arrays (no intermediate buffer, no copy), with
//! the GIL released while the simulator steps and renders; [`pool`] recycles the arrays Python
//! has dropped, so that steady-state stepping allocates nothing. Every bad input comes back as
//! a Python `ValueError`; nothing here panics on user input.

// The table above is the crate's map for its own developers: its modules are private (Python
// sees only the extension module), so its links resolve with `--document-private-items`.
#![allow(rustdoc::private_intra_doc_links)]

mod batch;
mod config;
mod frame;
mod gif;
mod policy;
mod pool;
mod rollout;
mod simulator;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The error every bad input becomes in Python.
pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Rust core of the `firefront` package: the wildfire-monitoring simulator of Viseras et al.
/// (IEEE Access 2021). Use the `firefront` package; this module is its implementation.
#[pymodule]
mod _firefront {
    #[pymodule_export]
    use crate::batch::Batch;
    #[pymodule_export]
    use crate::config::default_config;
    #[pymodule_export]
    use crate::gif::write_gif;
    #[pymodule_export]
    use crate::policy::{RustPolicy, episodes_report, evaluate};
    #[pymodule_export]
    use crate::rollout::{bench_batch, bench_env, policy_rollout, rollout};
    #[pymodule_export]
    use crate::simulator::Simulator;
    use pyo3::prelude::*;
    use pyo3::types::PyRange;

    /// Adds the seed ranges, so that Python tools (`firefront.sweep`) split seeds as the Rust
    /// side does instead of restating the numbers.
    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        use firefront_sim::seeds::{TEST_SEEDS, TRAIN_SEEDS, VALIDATION_SEEDS};
        for (name, seeds) in
            [("TRAIN_SEEDS", TRAIN_SEEDS), ("VALIDATION_SEEDS", VALIDATION_SEEDS), ("TEST_SEEDS", TEST_SEEDS)]
        {
            // Through the type rather than `PyRange::new`, whose isize bounds would not hold the
            // u64 seeds on a 32-bit target.
            m.add(name, m.py().get_type::<PyRange>().call1((seeds.start, seeds.end))?)?;
        }
        Ok(())
    }
}
