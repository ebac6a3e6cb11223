"""The paper's ship steering task (Section 3.4) as a Gymnasium environment, stepped in
Rust: ask/tell by hand with `pgpe.PGPE`, then the same run through `pgpe.gym.train`.

    python examples/python/ship_steering.py [EPISODES]
"""

import sys

import gymnasium
import numpy as np

import pgpe
import pgpe.gym

episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 2000

env = gymnasium.make("pgpe/ShipSteering-v0")
policy = env.unwrapped.default_policy()  # the paper's controller: linear 3 → 2, bias, tanh
controller = pgpe.make_controller(policy, env.observation_space.shape[0], env.action_space.shape[0])


def episode(theta, seed):
    controller.set_params(list(theta))
    controller.reset()
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, r, terminated, truncated, _ = env.step(controller.act(obs))
        total, done = total + r, terminated or truncated
    return total


# ask/tell by hand
strategy = pgpe.PGPE(np.zeros(controller.num_params), seed=1, samples=10)
seen = 0
while seen < episodes:
    candidates = strategy.ask()
    strategy.tell([episode(theta, seed=seen + i) for i, theta in enumerate(candidates)])
    seen += len(candidates)
print(f"ask/tell: centre after {seen} episodes returns {episode(strategy.center, seed=10**6):.3f}")

# the same task through the training loop of `pgpe train` (bit for bit the Rust run)
result = pgpe.gym.train("pgpe/ShipSteering-v0", episodes=episodes, seed=1)
print(f"pgpe.gym.train: mean return {result.controller.evaluate(episodes=20):.3f} over 20 episodes")
