"""The Python module against the Rust library, bit for bit: `pgpe.gym.train` on a
`pgpe/` task with its paper controller is the loop of `pgpe train` (same μ_init,
strategy draws, episode seeds), so the saved files are the same bytes."""

import json

import pytest

import pgpe.gym


@pytest.mark.parametrize(
    "env, env_id, strategy, sets",
    [
        ("cartpole", "pgpe/CartPole-v0", "pgpe", {"samples": 4}),
        ("ship", "pgpe/ShipSteering-v0", "pgpe", {}),
        ("ship", "pgpe/ShipSteering-v0", "pgpe", {"numbers": "f32", "noise": "counter", "samples": 6}),
        ("ship", "pgpe/ShipSteering-v0", "pgpe", {"preset": "clipup"}),
        ("cartpole", "pgpe/CartPole-v0", "spsa", {}),
        ("cartpole", "pgpe/CartPole-v0", "es", {}),
    ],
)
def test_train_matches_the_cli_bit_for_bit(tmp_path, pgpe_cli, env, env_id, strategy, sets):
    rust, py = tmp_path / "rust.json", tmp_path / "py.json"
    args = ["train", "--env", env, "--strategy", strategy, "--seed", 11, "--episodes", 120, "--quiet", "--save", rust]
    for k, v in sets.items():
        args += ["--set", f"{k}={v}"]
    pgpe_cli(*args)
    kw = dict(sets)
    preset = kw.pop("preset", "paper")
    result = pgpe.gym.train(env_id, episodes=120, seed=11, strategy=strategy, preset=preset, progress=False, **kw)
    result.save(py)
    assert json.loads(py.read_text())["center"] == json.loads(rust.read_text())["center"]
    assert py.read_text() == rust.read_text()


def test_a_saved_rust_controller_evaluates_as_pgpe_eval(tmp_path, pgpe_cli):
    rust = tmp_path / "rust.json"
    pgpe_cli("train", "--env", "ship", "--seed", 2, "--episodes", 60, "--quiet", "--save", rust)
    out = json.loads(pgpe_cli("eval", rust, "--episodes", 5, "--seed", 9, "--json", "--quiet"))
    c = pgpe.gym.load(rust)
    assert c.evaluate(episodes=5, seed=9) == pytest.approx(out["mean"], rel=1e-12)
    # the default replay seed is the saved seed, as `pgpe eval`
    out = json.loads(pgpe_cli("eval", rust, "--episodes", 3, "--json", "--quiet"))
    assert c.evaluate(episodes=3) == pytest.approx(out["mean"], rel=1e-12)
