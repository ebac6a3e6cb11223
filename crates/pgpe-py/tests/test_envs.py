"""The paper's tasks as Gymnasium environments."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pgpe
import pgpe.envs


@pytest.mark.parametrize("env_id", sorted(pgpe.envs.ENV_IDS))
def test_check_env(env_id):
    env = gymnasium.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=1)
    assert obs.dtype == np.float64 and obs.shape == env.observation_space.shape


@pytest.mark.parametrize("env_id", sorted(pgpe.envs.ENV_IDS))
def test_a_seeded_episode_repeats(env_id):
    env = gymnasium.make(env_id)

    def episode():
        obs, _ = env.reset(seed=5)
        rng = np.random.default_rng(0)
        out = [obs]
        for _ in range(20):
            a = rng.uniform(-1, 1, env.action_space.shape)
            obs, r, term, trunc, _ = env.step(a)
            out.append(np.append(obs, r))
            if term or trunc:
                break
        return out

    for x, y in zip(episode(), episode()):
        np.testing.assert_array_equal(x, y)


def test_keywords_are_the_tables_fields():
    env = gymnasium.make("pgpe/ShipSteering-v0", noise=False)
    assert env.unwrapped.config["noise"] is False
    with pytest.raises(ValueError, match="`max_steps`"):
        gymnasium.make("pgpe/CartPole-v0", max_steps="long")
    with pytest.raises(ValueError, match="`no_such_field`"):
        gymnasium.make("pgpe/CartPole-v0", no_such_field=1)


def test_time_limit_truncates_and_step_after_the_end_raises():
    env = pgpe.envs.PgpeEnv("cartpole", max_steps=3)
    env.reset(seed=0)
    flags = [env.step(np.zeros(1))[2:4] for _ in range(3)]
    assert flags[-1] == (False, True) or flags[-1][0]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="`action`"):
        env.step(np.zeros(3))
