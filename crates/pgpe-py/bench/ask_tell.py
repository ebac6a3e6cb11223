"""Times ask + tell of `pgpe.PGPE` from Python with the peers' flavour (the Rust bench's
`optimizer_config`: the clipup preset in f32 with counter noise, σ_init = 0.1, no σ
floor, centre 1), the sphere evaluation excluded, and prints one JSON line per cell in
the format of the peer benchmark's records (lib, variant, n, p, dtype, reps, ask_ms,
eval_ms, tell_ms, gen_ms, p25/p75).

    python crates/pgpe-py/bench/ask_tell.py [NxP ...]      (default: 10000x200)
"""

import json
import sys
import time

import numpy as np

import pgpe


def cell(n, p, dtype, budget=3.0, warmup=2, min_reps=5, max_reps=200):
    kw = dict(preset="clipup", samples=p, sigma_init=0.1, sigma_min=0.0)
    if dtype == np.float32:
        kw.update(numbers="f32", noise="counter")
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
        "variant": f"ClipUp {np.dtype(dtype).name} from Python (pgpe.PGPE ask/tell)",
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
    sizes = sys.argv[1:] or ["10000x200"]
    for size in sizes:
        n, p = map(int, size.split("x"))
        for dtype in (np.float32, np.float64):
            print(json.dumps(cell(n, p, dtype)), flush=True)
