"""Episodes PGPE takes to solve CartPole-v1 (mean return ≥ 475 over 100 evaluation
episodes, seeds 10⁶ … 10⁶ + 99, no exploration), checked every 100 training episodes;
one JSON line per run.

    python crates/pgpe-py/bench/cartpole_solve.py SEED BUDGET
"""

import json
import sys
import time

import gymnasium

import pgpe.gym

seed, budget = int(sys.argv[1]), int(sys.argv[2])
env = gymnasium.make("CartPole-v1")
# the controller train builds for Discrete(2): linear 4 → 2 with bias, argmax
spec = {"kind": "linear", "bias": True, "output": "linear"}
evals = []


def check(record, strategy):
    if record["episodes"] % 100 == 0:
        c = pgpe.gym.Controller(spec, strategy.center, "CartPole-v1", ("argmax", 0), 4, 2)
        evals.append((record["episodes"], c.evaluate(100, seed=1_000_000, env=env)))


t = time.time()
result = pgpe.gym.train("CartPole-v1", episodes=budget, seed=seed, progress=False, callback=check)
wall = time.time() - t
solved = next((e for e, v in evals if v >= 475), None)
final = result.controller.evaluate(100, seed=1_000_000)
print(json.dumps({"seed": seed, "solved_at": solved, "final_eval": final, "wall_s_incl_evals": round(wall, 1), "evals": evals}))
