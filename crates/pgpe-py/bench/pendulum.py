"""PGPE on Pendulum-v1: train with the settings given as JSON (seed 0), then evaluate the
centre on 100 episodes (seeds 10⁶ …); one JSON line.

    python crates/pgpe-py/bench/pendulum.py BUDGET '{"policy": "jordan", "hidden": 8}'
"""

import json
import sys
import time

import pgpe.gym

budget, kw = int(sys.argv[1]), json.loads(sys.argv[2])
t = time.time()
result = pgpe.gym.train("Pendulum-v1", episodes=budget, seed=0, progress=False, **kw)
wall = time.time() - t
score = result.controller.evaluate(100, seed=1_000_000)
print(json.dumps({"kw": kw, "budget": budget, "final_mean": result.final_mean, "eval100": score, "train_s": round(wall, 1)}))
