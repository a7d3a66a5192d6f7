"""The Python package against the command line: the same seeds give the same numbers."""

import json
import os
import subprocess
import textwrap

import pandas as pd
import pyarrow.parquet as pq
import pytest

import preyswarm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLI = os.environ.get("PREYSWARM", os.path.join(ROOT, "target", "release", "preyswarm"))


def cli(*args, cwd):
    subprocess.run([CLI, *args], cwd=cwd, check=True, capture_output=True)


def test_a_run_is_the_cli_run_of_the_same_seed(tmp_path):
    cli("run", "--preset", "thesis-efficiency", "--seed", "7", "--set", "colony.robots=6", "--out", "r", "-q", cwd=tmp_path)
    r = preyswarm.run("thesis-efficiency", seed=7, set={"colony.robots": 6})
    on_disk = preyswarm.read(tmp_path / "r")
    pd.testing.assert_frame_equal(r["events"], on_disk["events"])
    pd.testing.assert_frame_equal(r["timeseries"], on_disk["timeseries"])
    pd.testing.assert_frame_equal(r["robots"], on_disk["robots"])
    pd.testing.assert_frame_equal(r["robot_summary"], on_disk["robot_summary"])
    assert r["summary"] == on_disk["summary"]
    # A row per robot: the figures of its record in summary.json.
    table = r["robot_summary"].set_index("robot")
    for robot in r["summary"]["robots"]:
        row = table.loc[robot["name"]]
        assert row["final_p_leave"] == robot["final_p_leave"] and row["exits"] == robot["exits"]
        assert row["front_gain"] == robot["traits"]["front_gain"] and row["n_t"] == robot["thresholds"]["n_t"]
        assert bool(row["upload_whole"]) == robot["upload"]["whole"]
    # The long form pivots back to the wide table's P_l columns, and counts its states.
    wide = r["robots"].pivot(index="time_s", columns="robot", values="p_leave")
    for name in wide.columns:
        assert (wide[name].to_numpy() == r["timeseries"][f"pl_{name}"].to_numpy()).all()
    counts = r["robots"].groupby(["time_s", "state"]).size().unstack(fill_value=0)
    assert (counts["rest"].to_numpy() == r["timeseries"]["rest"].to_numpy()).all()
    assert on_disk["manifest"]["seed"] == 7
    assert r["timeseries"]["time_s"].dtype.kind == "i" and r["timeseries"]["nu"].dtype.kind == "f"
    assert pd.api.types.is_string_dtype(r["events"]["robot"])
    # Runs of different teams concatenate in the long form.
    other = preyswarm.run("thesis-efficiency", seed=8, set={"colony.robots": 3, "run.duration": 100})
    both = pd.concat([r["robots"].assign(run=1), other["robots"].assign(run=2)])
    assert set(both.groupby("run")["robot"].nunique()) == {6, 3}


def test_overrides_of_every_kind_and_bad_ones_refused():
    r = preyswarm.run(
        "thesis-control",
        seed=2,
        set={"run.duration": 300.0, "uplink.enabled": False, "traits.speed": {"dist": "constant", "value": 1.0}},
    )
    assert r["summary"]["duration_s"] == 300.0
    with pytest.raises(ValueError, match="body.top_speed"):
        preyswarm.run("thesis-efficiency", set={"body.top_speed": 1e300})


PLAN = textwrap.dedent(
    """
    preset = "thesis-efficiency"
    sets = ["run.duration=300"]
    seed = 4
    replicates = 3
    [paired]
    control = ['leaving.rule="constant"', "leaving.constant_p=1"]
    [[factor]]
    key = "colony.robots"
    values = [2, 4]
    """
)


def test_a_sweep_is_the_cli_sweep_and_its_parquet_is_typed(tmp_path):
    plan = tmp_path / "plan.toml"
    plan.write_text(PLAN)
    cli("sweep", str(plan), "--out", "cli", "-q", cwd=tmp_path)
    s = preyswarm.sweep(plan, tmp_path / "py")
    for name in ["results.csv", "results.parquet", "summary.csv"]:
        assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "py" / name).read_bytes(), name
    results = s["results"]
    assert len(results) == 6
    assert results["colony.robots"].dtype == "int64" and results["seed"].dtype == "int64"
    assert results["nu_base"].dtype == "float64" and pd.api.types.is_string_dtype(results["preyswarm_version"])
    table = pq.read_table(tmp_path / "py" / "results.parquet")
    assert str(table.schema.field("run").type) == "int64"
    assert str(table.schema.field("nu_ratio").type) == "double"
    assert str(table.schema.field("preyswarm_version").type) == "string"
    assert pq.read_metadata(tmp_path / "py" / "results.parquet").metadata[b"plan_hash"].decode() == s["manifest"]["plan_hash"]
    # Rows match the CSV the command line wrote, value for value.
    csv = pd.read_csv(tmp_path / "cli" / "results.csv")
    pd.testing.assert_frame_equal(csv, results, check_dtype=False)


def test_read_takes_a_report_directory(tmp_path):
    cli("reproduce", "--pairs", "3", "--out", "rep", "-q", cwd=tmp_path)
    rep = preyswarm.read(tmp_path / "rep")
    assert "hypotheses" in rep["tables"] and rep["manifest"]["command"] == "reproduce"
    with pytest.raises(ValueError, match="not a preyswarm"):
        preyswarm.read(tmp_path)
