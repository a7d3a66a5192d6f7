"""preyswarm from Python: runs, sweeps and their directories as pandas data frames.

    import preyswarm
    r = preyswarm.run("thesis-efficiency", seed=3, set={"colony.robots": 6})
    r["timeseries"].plot(x="time_s", y="nu")
    s = preyswarm.sweep("plan.toml", out="sweeps/size")
    s["results"].groupby("colony.robots")["nu_base"].mean()
    d = preyswarm.read("runs/thesis-efficiency-s1-abcdef12")

Every table comes back as a pandas DataFrame (``pyarrow=True``: a pyarrow Table), with
the columns documented in preyswarm's README; ``summary`` and ``manifest`` are dicts.
"""

import io
import json
import os

import pandas as pd

from . import _preyswarm

__all__ = ["run", "sweep", "read", "__version__"]
__version__ = _preyswarm.VERSION


def _toml_value(v):
    """A Python value as one TOML value, for a ``--set`` override."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as a configuration value")


def _sets(set):
    if set is None:
        return []
    if isinstance(set, dict):
        return [f"{k}={_toml_value(v)}" for k, v in set.items()]
    return list(set)


def _table(text, pyarrow):
    df = pd.read_csv(io.StringIO(text))
    if pyarrow:
        import pyarrow as pa

        return pa.Table.from_pandas(df, preserve_index=False)
    return df


def run(preset_or_path, seed=None, set=None, pyarrow=False):
    """Runs one experiment (a preset's name or a configuration file's path) and returns
    ``{"events", "timeseries", "robots", "robot_summary", "summary"}``: the same numbers
    ``preyswarm run`` writes. ``robots`` is the long form, one row per robot per second
    (``time_s``, ``robot``, ``state``, ``p_leave``), which concatenates across runs whatever
    their teams; ``robot_summary`` one row per robot of its figures at the end. ``set`` is a
    dict of configuration keys to values (or a list of ``key=value``)."""
    events, timeseries, robots, table, summary = _preyswarm.run(str(preset_or_path), seed, _sets(set))
    return {
        "events": _table(events, pyarrow),
        "timeseries": _table(timeseries, pyarrow),
        "robots": _table(robots, pyarrow),
        "robot_summary": _table(table, pyarrow),
        "summary": json.loads(summary),
    }


def sweep(plan, out, resume=False, threads=None, pyarrow=False):
    """Runs the sweep of the plan file ``plan`` into the directory ``out`` (``resume``
    continues one there) and returns it as :func:`read` does."""
    _preyswarm.sweep(os.fspath(plan), os.fspath(out), resume, threads)
    return read(out, pyarrow=pyarrow)


def read(path, pyarrow=False):
    """Reads any preyswarm directory: a run's (``events``, ``timeseries``, ``robots`` from
    ``robot_timeseries.csv``, ``robot_summary``, ``summary``, ``manifest``), a sweep's (``results`` from Parquet, ``summary``, ``manifest``), or a
    report's (every table under ``tables/`` by name, ``manifest``)."""
    path = os.fspath(path)
    join = lambda *p: os.path.join(path, *p)  # noqa: E731
    manifest = json.load(open(join("manifest.json"))) if os.path.exists(join("manifest.json")) else None
    if os.path.exists(join("results.parquet")):
        import pyarrow.parquet as pq

        results = pq.read_table(join("results.parquet"))
        summary = pd.read_csv(join("summary.csv"))
        if pyarrow:
            import pyarrow as pa

            summary = pa.Table.from_pandas(summary, preserve_index=False)
        else:
            results = results.to_pandas()
        return {"results": results, "summary": summary, "manifest": manifest}
    if os.path.exists(join("events.csv")):
        out = {"events": _table(open(join("events.csv"), encoding="utf-8-sig").read(), pyarrow)}
        if os.path.exists(join("timeseries.csv")):
            out["timeseries"] = _table(open(join("timeseries.csv")).read(), pyarrow)
        if os.path.exists(join("robot_timeseries.csv")):
            out["robots"] = _table(open(join("robot_timeseries.csv")).read(), pyarrow)
        if os.path.exists(join("robot_summary.csv")):
            out["robot_summary"] = _table(open(join("robot_summary.csv")).read(), pyarrow)
        if os.path.exists(join("summary.json")):
            out["summary"] = json.load(open(join("summary.json")))
        out["manifest"] = manifest
        return out
    if os.path.isdir(join("tables")):
        tables = {
            name[:-4]: _table(open(join("tables", name)).read(), pyarrow)
            for name in sorted(os.listdir(join("tables")))
            if name.endswith(".csv")
        }
        return {"tables": tables, "manifest": manifest}
    raise ValueError(f"{path}: not a preyswarm run, sweep or report directory")
