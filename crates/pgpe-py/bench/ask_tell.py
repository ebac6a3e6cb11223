"""Times ask + tell of `pgpe.PGPE` from Python with the peers' flavour (the Rust bench's
`optimizer_config`: the clipup preset, σ_init = 0.1, no σ floor, centre 1) in f32 with
counter noise, f32 with the shared noise table, and f64, the sphere evaluation excluded,
and prints one JSON line per cell and variant in the format of the peer benchmark's
records (lib, variant, n, p, dtype, reps, ask_ms, eval_ms, tell_ms, gen_ms, p25/p75).

    python crates/pgpe-py/bench/ask_tell.py [NxP ...]      (default: $PEERS_SIZES, else 10000x200)

As a row of the peer benchmark (`PEERS_EXTRA_CMDS="python crates/pgpe-py/bench/ask_tell.py"`)
it takes the cells and the repetitions from the harness's variables: `PEERS_SIZES`,
`PEERS_WARMUP`, `PEERS_MIN_REPS`, `PEERS_MAX_REPS`, `PEERS_BUDGET_S` and, for cells with
N·P ≥ 5·10⁷, `PEERS_LARGE_REPS` generations after one warm-up.
"""

import json
import os
import sys
import time

import numpy as np

import pgpe


def env(name, default, kind=int):
    v = os.environ.get(name, "").strip()
    return kind(v) if v else default


def cell(n, p, dtype, noise):
    budget, warmup = env("PEERS_BUDGET_S", 3.0, float), env("PEERS_WARMUP", 2)
    min_reps, max_reps = env("PEERS_MIN_REPS", 5), env("PEERS_MAX_REPS", 200)
    large = n * p >= 5 * 10**7
    if large:
        warmup, reps = 1, env("PEERS_LARGE_REPS", 3)
    kw = dict(preset="clipup", samples=p, sigma_init=0.1, sigma_min=0.0)
    if dtype == np.float32:
        kw.update(numbers="f32", noise=noise)
    s = pgpe.PGPE(np.ones(n), seed=0, **kw)
    ask, ev, tell = [], [], []

    def generation():
        t0 = time.perf_counter()
        x = s.ask()
        t1 = time.perf_counter()
        f = -np.einsum("ij,ij->i", x, x, dtype=np.float64)
        t2 = time.perf_counter()
        s.tell(f)
        t3 = time.perf_counter()
        return t1 - t0, t2 - t1, t3 - t2

    for _ in range(warmup):
        generation()
    if not large:
        # one probe generation sizes the timed ones to the budget
        a, e, t = generation()
        reps = int(np.clip(budget / max(a + t, 1e-9), min_reps, max_reps))
    for _ in range(reps):
        a, e, t = generation()
        ask.append(a)
        ev.append(e)
        tell.append(t)
    gen = np.array(ask) + np.array(tell)
    ms = lambda xs: float(np.median(xs) * 1e3)  # noqa: E731
    return {
        "lib": "pgpe-py",
        "variant": f"ClipUp {np.dtype(dtype).name}{' table' if noise == 'table' else ''}"
        " from Python (pgpe.PGPE ask/tell)",
        "n": n,
        "p": p,
        "dtype": np.dtype(dtype).name,
        "reps": reps,
        "ask_ms": ms(ask),
        "eval_ms": ms(ev),
        "tell_ms": ms(tell),
        "gen_ms": ms(gen),
        "gen_p25_ms": float(np.percentile(gen, 25) * 1e3),
        "gen_p75_ms": float(np.percentile(gen, 75) * 1e3),
    }


if __name__ == "__main__":
    sizes = sys.argv[1:] or os.environ.get("PEERS_SIZES", "10000x200").split(",")
    for size in sizes:
        n, p = map(int, size.strip().split("x"))
        for dtype, noise in ((np.float32, "counter"), (np.float32, "table"), (np.float64, None)):
            print(json.dumps(cell(n, p, dtype, noise)), flush=True)
