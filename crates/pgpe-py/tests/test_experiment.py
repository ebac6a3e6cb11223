"""Experiments from Python: the TOML of `pgpe run`, or the same table as a dict; a
`[curriculum]` file as `pgpe run` plays it."""

import json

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


def test_evaluated_curves_come_back_with_eval_every():
    plain = pgpe.run_experiment(TABLE, runs=2)
    assert plain.evaluated == {}
    r = pgpe.run_experiment(dict(TABLE, eval_every=100, eval_episodes=3), runs=2)
    assert list(r.evaluated) == r.labels
    for arm, label in enumerate(r.labels):
        e = r.evaluated[label]
        np.testing.assert_array_equal(e["episodes"], [0, 100, 200])
        runs = [x for x in r.runs if x["arm"] == arm]
        values = np.array([x["eval_values"] for x in runs])
        assert values.shape == (2, 3)
        np.testing.assert_allclose(e["mean"], values.mean(axis=0), rtol=1e-12)
        # the sampled curves do not move when evaluations are added
        np.testing.assert_array_equal(r.curves[label]["mean"], plain.curves[label]["mean"])


def test_experiment_errors_name_the_field():
    with pytest.raises(ValueError, match="`runs`"):
        pgpe.run_experiment(dict(TABLE, runs="many"))
    with pytest.raises(ValueError, match="runs"):
        pgpe.run_experiment(TABLE, runs=0)
    with pytest.raises(ValueError, match=r"`arms\[0\]\.strategy\.samples`"):
        bad = dict(TABLE, arms=[{"label": "x", "strategy": {"kind": "pgpe", "samples": 3}}])
        pgpe.run_experiment(bad)


# 1 arm × 2 runs × 8 episodes of 20 steps per phase, two phases
CURRICULUM = """name = "tiny_curriculum"
runs = 2
seed = 3
episodes = 8
record_every = 4
window = 4
env = { kind = "grasp", max_steps = 20 }
policy = { kind = "jordan", hidden = 4, output = "tanh" }

[[arms]]
label = "PGPE (SyS)"
strategy = { kind = "pgpe" }

[curriculum]
phases = [1, 2]
test_episodes = 5
"""

# the files whose contents hold wall times, and the folder's lock (the writer's process)
TIMED = {"success.md", "success.json", ".lock"}


def test_a_curriculum_runs_as_pgpe_run_does(tmp_path, pgpe_cli):
    file = tmp_path / "tiny.toml"
    file.write_text(CURRICULUM)
    rust, py = tmp_path / "rust", tmp_path / "py"
    pgpe_cli("run", file, "--out", rust, "--quiet")
    r = pgpe.run_experiment(file, out=py)
    assert isinstance(r, pgpe.CurriculumResult)
    label = "PGPE (SyS)"
    assert r.labels == [label] and [p.phase for p in r.phases] == [1, 2]
    # the phases end to end, as curves.csv
    c = r.curves[label]
    np.testing.assert_array_equal(c["episodes"], [4, 8, 12, 16])
    assert c["mean"].shape == c["std"].shape == (4,) and c["mean"].dtype == np.float64 and c["runs"] == 2
    np.testing.assert_array_equal(c["mean"], np.concatenate([p.curves[label]["mean"] for p in r.phases]))
    for p in r.phases:
        assert isinstance(p, pgpe.PhaseResult) and p.name == f"tiny_curriculum phase {p.phase}"
        np.testing.assert_array_equal(p.curves[label]["episodes"], [4, 8])
        assert p.values(label).shape == (2, 2) and len(p.runs) == 2
        assert p.runs[0]["final_center"].shape == (4 * (35 + 8) + 4 + 8 * 4 + 8,)
        assert p.success[label].shape == p.held[label].shape == (2,)
        assert np.all((0 <= p.success[label]) & (p.success[label] <= p.held[label]) & (p.held[label] <= 1))
    assert r.success_rates(label).shape == r.held_rates(label).shape == (2, 2)
    # the same files, byte for byte (but the wall times)
    files = sorted(f.relative_to(rust) for f in rust.rglob("*") if f.is_file())
    assert files == sorted(f.relative_to(py) for f in py.rglob("*") if f.is_file())
    assert {"curves.csv", "phase1/curves.csv", "phase2/runs.csv", "best_phase2.json"} <= {str(f) for f in files}
    for f in files:
        if str(f) not in TIMED:
            assert (py / f).read_bytes() == (rust / f).read_bytes(), f
    for f in ["success.json"]:
        a, b = json.loads((py / f).read_text()), json.loads((rust / f).read_text())
        del a["wall_s"], b["wall_s"]
        assert a == b
    # in memory: the same numbers
    m = pgpe.run_experiment(file)
    np.testing.assert_array_equal(m.curves[label]["mean"], c["mean"])
    for p, q in zip(m.phases, r.phases):
        np.testing.assert_array_equal(p.success[label], q.success[label])
        np.testing.assert_array_equal(p.runs[1]["final_center"], q.runs[1]["final_center"])


def test_a_failed_phase_is_named_and_the_phases_before_it_are_kept(tmp_path):
    file = tmp_path / "tiny.toml"
    file.write_text(CURRICULUM)
    out = tmp_path / "out"
    out.mkdir()
    (out / "phase2").write_text("in the way\n")  # phase 2's folder cannot be made
    with pytest.raises(OSError, match=r"^phase 2: .*phase2"):
        pgpe.run_experiment(file, out=out)
    assert (out / "phase1" / "curves.csv").is_file()


def test_curriculum_errors_name_the_field(tmp_path):
    def toml(text):
        path = tmp_path / "c.toml"
        path.write_text(text)
        return path

    base = CURRICULUM.split("[curriculum]")[0]
    with pytest.raises(ValueError, match=r"`curriculum\.phases`"):
        pgpe.run_experiment(toml(base + "[curriculum]\nphases = [5]\n"))
    with pytest.raises(ValueError, match=r"`curriculum\.test_episodes`"):
        pgpe.run_experiment(toml(base + "[curriculum]\ntest_episodes = 0\n"))
    with pytest.raises(ValueError, match=r"`curriculum`.*phase = \[1\]"):
        pgpe.run_experiment(toml(base + "[curriculum]\nphase = [1]\n"))
    with pytest.raises(ValueError, match=r"`curriculum`.*grasp"):
        pgpe.run_experiment(dict(TABLE, curriculum={}))
    grasp = dict(TABLE, env={"kind": "grasp", "max_steps": 20}, policy={"kind": "jordan", "hidden": 2})
    with pytest.raises(ValueError, match=r"`curriculum\.phases`"):
        pgpe.run_experiment(dict(grasp, curriculum={"phases": [1, 1]}))
    with pytest.raises(ValueError, match=r"`curriculum\.phase`"):
        pgpe.run_experiment(dict(grasp, curriculum={"phase": [1]}))
    with pytest.raises(ValueError, match=r"`curriculum`"):
        pgpe.run_experiment(dict(grasp, curriculum=3))
