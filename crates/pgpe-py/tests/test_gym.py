"""Training on Gymnasium: the loop, the controller, saved files, workers."""

import json

import gymnasium
import numpy as np
import pytest

import pgpe.gym


def test_train_on_cartpole_v1_and_evaluate(tmp_path):
    r = pgpe.gym.train("CartPole-v1", episodes=200, seed=0, progress=False)
    assert r.episodes == 200 and len(r.history) == 100
    h = r.history[-1]
    assert set(h) == {"episodes", "mean_return", "best_return", "mean_sigma"}
    assert h["episodes"] == 200 and h["mean_sigma"] > 0
    assert r.center.shape == (10,)  # linear 4 → 2 with bias
    env = gymnasium.make("CartPole-v1")
    obs, _ = env.reset(seed=0)
    assert r.controller.act(obs) in (0, 1)
    score = r.controller.evaluate(episodes=5, seed=3)
    assert 8 <= score <= 500
    path = tmp_path / "c.json"
    r.save(path)
    saved = json.loads(path.read_text())
    assert saved["env"] == {"kind": "gymnasium", "id": "CartPole-v1"} and saved["episodes"] == 200
    assert saved["center"] == r.center.tolist()
    c = pgpe.gym.load(path)
    np.testing.assert_array_equal(c.params, r.center)
    assert c.evaluate(episodes=5, seed=3) == score


def test_box_actions_are_tanh_scaled_to_the_bounds():
    r = pgpe.gym.train("Pendulum-v1", episodes=8, seed=1, progress=False, policy="jordan", hidden=3)
    assert r.controller.policy == {"kind": "jordan", "hidden": 3, "output": "tanh"}
    env = gymnasium.make("Pendulum-v1")
    obs, _ = env.reset(seed=0)
    a = r.controller.act(obs)
    assert a.shape == (1,) and -2.0 <= a[0] <= 2.0


def test_workers_give_the_same_run():
    kw = dict(episodes=24, seed=4, progress=False, samples=4)
    one = pgpe.gym.train("CartPole-v1", workers=1, **kw)
    two = pgpe.gym.train("CartPole-v1", workers=2, **kw)
    np.testing.assert_array_equal(one.center, two.center)
    assert one.history == two.history


def test_obs_norm_is_folded_into_a_saved_linear_controller(tmp_path):
    r = pgpe.gym.train("CartPole-v1", episodes=40, seed=2, obs_norm=True, progress=False)
    mean, std = r.controller.obs_norm
    assert mean.shape == (4,) and np.all(std > 0)
    path = tmp_path / "n.json"
    r.save(path)
    plain = pgpe.gym.load(path)
    env = gymnasium.make("CartPole-v1")
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs = obs.astype(np.float64)
        raw_r = r.controller._c.act((obs - mean) / std)
        raw_p = plain._c.act(obs)
        np.testing.assert_allclose(raw_r, raw_p, rtol=1e-9, atol=1e-9)
        obs, *_ = env.step(env.action_space.sample())


def test_a_jordan_controller_with_obs_norm_saves_for_pgpe_eval(tmp_path, pgpe_cli):
    ship = {"max_steps": 50}
    r = pgpe.gym.train("pgpe/ShipSteering-v0", episodes=24, seed=3, policy="jordan", hidden=3, obs_norm=True, env_kwargs=ship, progress=False)
    assert r.controller.policy == {"kind": "jordan", "hidden": 3, "output": "tanh"}
    mean, std = r.controller.obs_norm
    assert mean.shape == (3,) and np.all(std > 0)
    path = tmp_path / "j.json"
    r.save(path)
    saved = json.loads(path.read_text())
    assert saved["policy"] == r.controller.policy and saved["env"]["max_steps"] == 50
    assert len(saved["center"]) == r.center.size == 3 * 5 + 3 + 2 * 3 + 2
    plain = pgpe.gym.load(path)
    assert plain.obs_norm is None
    # the saved controller on raw observations acts as the trained one on standardised
    # observations, step after step (the fed-back outputs included)
    env = gymnasium.make("pgpe/ShipSteering-v0", **ship)
    obs, _ = env.reset(seed=0)
    r.controller.reset()
    plain.reset()
    for _ in range(40):
        a = r.controller.act(obs)
        np.testing.assert_allclose(plain.act(obs), a, rtol=1e-9, atol=1e-12)
        obs, *_ = env.step(a)
    # the binary plays the file as the module plays the trained controller
    out = json.loads(pgpe_cli("eval", path, "--episodes", 5, "--seed", 9, "--json", "--quiet"))
    assert r.controller.evaluate(episodes=5, seed=9) == pytest.approx(out["mean"], rel=1e-9)
    assert plain.evaluate(episodes=5, seed=9) == pytest.approx(out["mean"], rel=1e-9)


def test_obs_norm_cannot_be_saved_with_a_bias_free_linear_controller(tmp_path):
    # the paper's cart-pole controller has no bias to take the observations' mean
    r = pgpe.gym.train("pgpe/CartPole-v0", episodes=4, seed=1, obs_norm=True, progress=False)
    assert r.controller.policy["bias"] is False
    with pytest.raises(ValueError, match="`obs_norm`.*`policy.bias`"):
        r.save(tmp_path / "c.json")
    assert not (tmp_path / "c.json").exists()


def test_train_errors_name_the_argument():
    with pytest.raises(ValueError, match="`episodes`"):
        pgpe.gym.train("CartPole-v1", episodes=0)
    with pytest.raises(ValueError, match="`workers`"):
        pgpe.gym.train("CartPole-v1", episodes=2, workers=0)
    with pytest.raises(ValueError, match="`policy`"):
        pgpe.gym.train("CartPole-v1", episodes=2, policy="mlp")
    with pytest.raises(ValueError, match="`learning_rate`"):
        pgpe.gym.train("CartPole-v1", episodes=2, learning_rate=0)
    with pytest.raises(ValueError, match="`strategy`"):
        pgpe.gym.train("CartPole-v1", episodes=2, strategy="cma")
