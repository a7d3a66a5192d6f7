//! The native part of the `preyswarm` Python package: a run's files as text, and a sweep
//! run into its directory. The Python side (`preyswarm/__init__.py`) turns them into data
//! frames.

use preyswarm_sim::config::Loaded;
use preyswarm_sim::{RunOptions, output, run as run_sim};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

/// Loads a preset by name or a configuration file by path, with `key=value` overrides.
fn load(preset_or_path: &str, sets: &[String]) -> PyResult<Loaded> {
    let loaded = if preyswarm_sim::presets::text(preset_or_path).is_some() {
        Loaded::preset(preset_or_path, sets)
    } else {
        Loaded::file(Path::new(preset_or_path), sets)
    };
    loaded.map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Runs one experiment and returns its files' texts: (events.csv, timeseries.csv,
/// robot_timeseries.csv, robot_summary.csv, summary.json), the same bytes `preyswarm run`
/// writes.
#[pyfunction]
#[pyo3(signature = (preset_or_path, seed=None, sets=Vec::new()))]
fn run(
    py: Python<'_>,
    preset_or_path: &str,
    seed: Option<u64>,
    sets: Vec<String>,
) -> PyResult<(String, String, String, String, String)> {
    let loaded = load(preset_or_path, &sets)?;
    let seed = seed.unwrap_or(loaded.config.run.seed);
    let result = py
        .detach(|| run_sim(&loaded.config, seed, RunOptions::default()))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let events = output::events_csv(&result);
    let names = result.robots.iter().map(|r| r.name.as_str());
    let (timeseries, robots) = preyswarm_sim::timeseries::timeseries_csvs(&result.timeseries, names);
    let table = output::robot_summary_csv(&result);
    let summary = serde_json::to_string_pretty(&output::summary_json(&result)).expect("JSON serialises");
    Ok((events, timeseries, robots, table, summary))
}

/// Runs the sweep of the plan file `plan` into `out` (resuming what is there with
/// `resume`) and returns the directory.
#[pyfunction]
#[pyo3(signature = (plan, out, resume=false, threads=None))]
fn sweep(py: Python<'_>, plan: PathBuf, out: PathBuf, resume: bool, threads: Option<usize>) -> PyResult<PathBuf> {
    let text = std::fs::read_to_string(&plan).map_err(|e| PyValueError::new_err(format!("{}: {e}", plan.display())))?;
    let s = preyswarm_sim::sweep::Sweep::new(&text, &plan.display().to_string())
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.detach(|| preyswarm::sweep_dir::run_sweep(&s, &out, resume, threads, true))
        .map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
    Ok(out)
}

/// The native module.
#[pymodule]
fn _preyswarm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add("VERSION", preyswarm_sim::VERSION)?;
    Ok(())
}
