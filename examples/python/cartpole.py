"""PGPE on Gymnasium's CartPole-v1: train a linear controller, evaluate it on 100 fresh
episodes (solved at a mean of 475), save it in the format of `pgpe train --save`.

    python examples/python/cartpole.py [EPISODES]
"""

import sys

import pgpe.gym

episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
result = pgpe.gym.train("CartPole-v1", episodes=episodes, seed=0)
score = result.controller.evaluate(episodes=100, seed=1_000_000)
print(f"CartPole-v1 after {result.episodes} episodes: mean return {score:.1f} over 100 episodes")
result.save("cartpole_v1.json")
