//! `SummaryWriter`: ficl-tensorboard's event-file writer from Python (scalars on a step axis).
//!
//! For Python users who want the same event files as `ficl train` writes, and for the test that
//! reads this writer's files back with the `tensorboard` package's own loader. A subset of
//! PyTorch's `SummaryWriter` interface: `add_scalar(tag, value, step)`, `flush()`, `close()`.

use std::path::PathBuf;
use std::sync::Mutex;

use ficl_tensorboard::EventWriter;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// Writes one event file into `log_dir` (created if missing).
#[pyclass(frozen, module = "ficl._ficl")]
pub struct SummaryWriter {
    writer: Mutex<Option<EventWriter>>,
    path: PathBuf,
}

fn io_error(e: std::io::Error) -> PyErr {
    PyOSError::new_err(e.to_string())
}

impl SummaryWriter {
    fn with<R>(&self, f: impl FnOnce(&mut EventWriter) -> std::io::Result<R>) -> PyResult<R> {
        let mut guard = self
            .writer
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the writer is in use by another thread"))?;
        let w = guard
            .as_mut()
            .ok_or_else(|| PyValueError::new_err("the writer is closed"))?;
        f(w).map_err(io_error)
    }
}

#[pymethods]
impl SummaryWriter {
    #[new]
    fn new(log_dir: PathBuf) -> PyResult<Self> {
        let w = EventWriter::create(&log_dir).map_err(|e| {
            PyOSError::new_err(format!(
                "cannot create an event file in {}: {e}",
                log_dir.display()
            ))
        })?;
        Ok(Self {
            path: w.path().to_path_buf(),
            writer: Mutex::new(Some(w)),
        })
    }

    /// The event file's path.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Appends scalar `value` of series `tag` at `step` (`wall_time`: seconds since the epoch,
    /// default now).
    #[pyo3(signature = (tag, value, step, wall_time=None))]
    fn add_scalar(&self, tag: &str, value: f64, step: i64, wall_time: Option<f64>) -> PyResult<()> {
        if tag.is_empty() {
            return Err(PyValueError::new_err("tag must not be empty"));
        }
        self.with(|w| match wall_time {
            Some(t) => w.add_scalars_at(step, t, &[(tag, value as f32)]),
            None => w.add_scalar(tag, value as f32, step),
        })
    }

    /// Writes buffered events to the file.
    fn flush(&self) -> PyResult<()> {
        self.with(|w| w.flush())
    }

    /// Flushes and closes the file; later calls other than `close` raise `ValueError`.
    fn close(&self) -> PyResult<()> {
        let mut guard = self
            .writer
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the writer is in use by another thread"))?;
        if let Some(mut w) = guard.take() {
            w.flush().map_err(io_error)?;
        }
        Ok(())
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    fn __exit__(
        &self,
        _ty: Option<Bound<'_, PyAny>>,
        _value: Option<Bound<'_, PyAny>>,
        _tb: Option<Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        self.close()?;
        Ok(false)
    }
}
