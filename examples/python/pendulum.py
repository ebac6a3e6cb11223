"""PGPE on Gymnasium's Pendulum-v1 (a Box action: the controller's tanh output scaled to
[-2, 2]): the ClipUp preset with standardised observations.

    python examples/python/pendulum.py [EPISODES]
"""

import sys

import pgpe.gym

episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 6000
result = pgpe.gym.train("Pendulum-v1", episodes=episodes, seed=0, preset="clipup", obs_norm=True, hidden=8, policy="jordan")
score = result.controller.evaluate(episodes=100, seed=1_000_000)
print(f"Pendulum-v1 after {result.episodes} episodes: mean return {score:.1f} over 100 episodes")
