"""Experiments from Python: the TOML of `pgpe run`, or the same table as a dict."""

import numpy as np
import pytest

import pgpe
from conftest import ROOT

SMOKE = ROOT / "experiments" / "smoke.toml"

TABLE = {
    "name": "smoke",
    "runs": 3,
    "seed": 7,
    "episodes": 200,
    "record_every": 20,
    "window": 20,
    "env": {"kind": "cartpole"},
    "policy": {"kind": "linear", "bias": False},
    "arms": [
        {"label": "PGPE (SyS)", "strategy": {"kind": "pgpe"}},
        {"label": "PGPE (no SyS)", "strategy": {"kind": "pgpe", "sampling": "plain", "samples": 1}},
    ],
}


def test_run_experiment_from_a_file_and_from_a_dict(tmp_path):
    a = pgpe.run_experiment(SMOKE, runs=2)
    b = pgpe.run_experiment(TABLE, runs=2, out=tmp_path / "out")
    assert a.labels == ["PGPE (SyS)", "PGPE (no SyS)"]
    for label in a.labels:
        ca, cb = a.curves[label], b.curves[label]
        np.testing.assert_array_equal(ca["episodes"], np.arange(20, 201, 20))
        assert ca["mean"].dtype == np.float64 and ca["runs"] == 2
        np.testing.assert_array_equal(ca["mean"], cb["mean"])
        assert a.values(label).shape == (2, 10)
    assert (tmp_path / "out" / "curves.csv").exists()


def test_experiment_errors_name_the_field():
    with pytest.raises(ValueError, match="`runs`"):
        pgpe.run_experiment(dict(TABLE, runs="many"))
    with pytest.raises(ValueError, match="runs"):
        pgpe.run_experiment(TABLE, runs=0)
    with pytest.raises(ValueError, match=r"`arms\[0\]\.strategy\.samples`"):
        bad = dict(TABLE, arms=[{"label": "x", "strategy": {"kind": "pgpe", "samples": 3}}])
        pgpe.run_experiment(bad)
