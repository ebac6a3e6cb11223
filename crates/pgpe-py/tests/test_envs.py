"""The paper's tasks as Gymnasium environments."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pgpe
import pgpe.envs


#: The tasks with a picture and their frame shapes (height, width, 3).
DRAWN = {
    "pgpe/FlexCube-v0": (270, 480, 3),
    "pgpe/Biped-v0": (420, 420, 3),
    "pgpe/ShipSteering-v0": (320, 640, 3),
    "pgpe/Grasp-v0": (420, 420, 3),
}


@pytest.mark.parametrize("env_id", sorted(pgpe.envs.ENV_IDS))
def test_check_env(env_id):
    env = gymnasium.make(env_id)
    # with render_mode None, check_env also makes the env once per declared render mode
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=1)
    assert obs.dtype == np.float64 and obs.shape == env.observation_space.shape
    assert env.unwrapped.metadata["render_modes"] == (["rgb_array"] if env_id in DRAWN else [])
    assert env.render() is None


@pytest.mark.parametrize("env_id", sorted(DRAWN))
def test_check_env_with_frames(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped)
    assert env.unwrapped.metadata["render_fps"] > 0


def random_steps(env, seed, steps):
    """Resets `env` with `seed` and plays `steps` steps of seeded random actions."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        if term or trunc:
            break


@pytest.mark.parametrize("env_id", sorted(DRAWN))
def test_frames_follow_the_state(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    env.reset(seed=3)
    start = env.render()
    assert start.dtype == np.uint8 and start.shape == DRAWN[env_id]
    assert len(np.unique(start.reshape(-1, 3), axis=0)) > 3, "a blank frame"
    random_steps(env, 3, 30)
    later = env.render()
    assert later.shape == DRAWN[env_id]
    assert not np.array_equal(start, later), "two states, one frame"
    random_steps(env, 3, 30)
    np.testing.assert_array_equal(env.render(), later)
    # the frames of another environment in the same state are the same
    other = gymnasium.make(env_id, render_mode="rgb_array")
    random_steps(other, 3, 30)
    np.testing.assert_array_equal(other.render(), later)


def test_frames_leave_the_episode_unchanged():
    def episode(render_mode):
        env = gymnasium.make("pgpe/ShipSteering-v0", render_mode=render_mode)
        obs, _ = env.reset(seed=2)
        out = [np.append(obs, 0.0)]
        for _ in range(50):
            obs, r, _, _, _ = env.step(np.array([0.5, -0.2]))
            out.append(np.append(obs, r))
        return np.array(out)

    np.testing.assert_array_equal(episode(None), episode("rgb_array"))


def test_bad_render_mode_names_it():
    with pytest.raises(ValueError, match="`render_mode`"):
        pgpe.envs.PgpeEnv("ship", render_mode="human")
    with pytest.raises(ValueError, match="`render_mode`"):
        pgpe.envs.PgpeEnv("ship", render_mode="rgb")
    with pytest.raises(ValueError, match="`render_mode`.*`cartpole` has no picture"):
        gymnasium.make("pgpe/CartPole-v0", render_mode="rgb_array")
    with pytest.raises(ValueError, match="`render_mode`"):
        pgpe.envs.PgpeEnv("rastrigin", render_mode="rgb_array")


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
