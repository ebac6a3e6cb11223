"""PGPE on Gymnasium environments: ``train``, the trained ``Controller``, saved files.

``train(env_id, *, episodes, seed=0, …)`` plays the loop of the Rust ``pgpe train``:
ask → play each candidate for one episode → tell, until the episode budget is spent.

* Seeds as in the Rust experiments: ``pgpe train --seed S`` trains run 0 of an
  experiment with seed S, whose run seed is ``s = derive_run_seed(S, 0)``; μ_init is
  drawn from ``derive_seed(s, Init, 0)``, the strategy from ``derive_seed(s, Strategy,
  0)``, and episode e resets with ``derive_seed(s, Episode, e)``. On a ``pgpe/`` task
  with its paper controller this is the Rust loop itself: the same centre, bit for bit.
* Controllers: ``policy="linear"`` (W·obs + b) or ``"jordan"`` (``hidden`` units; also
  chosen by giving ``hidden``), or a policy dict of the saved-file format. ``Box``
  actions: a tanh output scaled to the bounds, a = low + (y + 1)(high − low)/2 (where
  the bounds are finite; y itself where not); ``Discrete(n)``: argmax of n linear
  outputs. On a ``pgpe/`` task the default is the paper's controller, and every
  controller's output goes to the task as it is (the task clips it), as in Rust, so a
  saved file means the same to ``pgpe eval``.
* ``obs_norm=True``: observations are standardised by running mean and standard
  deviation over every training step, frozen in the returned controller; a saved file
  carries them folded into the first layer (a Jordan network, or a linear controller
  with bias), so ``load`` and ``pgpe eval`` play the same controller on raw observations.
* ``workers > 1`` plays a generation's candidates in that many (spawned) processes; the
  environment must then be an id or a picklable factory.
* Files: ``result.save(path)`` writes the JSON of ``pgpe train --save`` (env,
  policy, seed, run, center, final_mean, episodes); ``load(path)`` reads it back.
"""

import json
import math
import os
import sys
import time

import gymnasium
import numpy as np
from gymnasium import spaces

from . import ES, PGPE, SPSA, _pgpe, derive_episode_seed, derive_run_seed, init_params

__all__ = ["train", "load", "Controller", "TrainResult"]


# ---------------------------------------------------------------------------------------
# Environments and controllers


def _make(env, env_kwargs):
    """A Gymnasium environment from an id or a factory."""
    if isinstance(env, str):
        return gymnasium.make(env, **(env_kwargs or {}))
    if callable(env):
        return env(**(env_kwargs or {}))
    raise ValueError("invalid value for `env_id`: a Gymnasium id or a factory")


def _pgpe_task(env):
    """The ``pgpe.envs.PgpeEnv`` inside `env`, if it is one."""
    from .envs import PgpeEnv

    inner = getattr(env, "unwrapped", env)
    return inner if isinstance(inner, PgpeEnv) else None


def _dims(env):
    """Observation dimension, controller output dimension and the action mapping."""
    obs = env.observation_space
    if not isinstance(obs, spaces.Box):
        raise ValueError(f"invalid value for `env_id`: observations must be a Box, got {obs}")
    obs_dim = int(np.prod(obs.shape))
    act = env.action_space
    if isinstance(act, spaces.Discrete):
        return obs_dim, int(act.n), ("argmax", int(act.start))
    if isinstance(act, spaces.Box):
        return obs_dim, int(np.prod(act.shape)), ("box", act.low.astype(np.float64).ravel(), act.high.astype(np.float64).ravel(), act.shape)
    raise ValueError(f"invalid value for `env_id`: actions must be Box or Discrete, got {act}")


def _policy_spec(policy, hidden, discrete, task):
    """The controller's settings (the saved-file ``policy`` object)."""
    if isinstance(policy, dict):
        return dict(policy)
    if policy is None or (policy == "default" and task is not None):
        if task is not None:
            return task.default_policy()
        policy = "linear"
    output = "linear" if discrete else "tanh"
    if policy == "linear" and hidden is None:
        return {"kind": "linear", "bias": True, "output": output}
    if policy in ("jordan", "linear"):
        return {"kind": "jordan", "hidden": 10 if hidden is None else int(hidden), "output": output}
    raise ValueError(f"invalid value for `policy`: {policy!r} (\"linear\", \"jordan\" or a policy dict)")


class Controller:
    """A trained controller: ``act(observation)`` → an action of the environment's space
    (no exploration), ``evaluate(episodes=100, seed=…)`` → mean return."""

    def __init__(self, policy, params, env_id, mapping, obs_dim, act_dim, obs_norm=None, env_kwargs=None, raw=False, seed=0):
        self.policy = dict(policy)
        self.seed = int(seed)
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs or {})
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self._mapping = mapping
        self._raw = raw
        self.obs_norm = obs_norm
        self._c = _pgpe.Controller(json.dumps(self.policy), obs_dim, act_dim, np.ascontiguousarray(params, dtype=np.float64))

    @property
    def params(self):
        """The parameters θ (the training run's final centre μ)."""
        return self._c.params

    def reset(self):
        """Clears the episode state (a Jordan network's context)."""
        self._c.reset()

    def _action(self, y):
        if self._raw:
            return y
        kind = self._mapping[0]
        if kind == "argmax":
            return int(np.argmax(y)) + self._mapping[1]
        low, high, shape = self._mapping[1], self._mapping[2], self._mapping[3]
        finite = np.isfinite(low) & np.isfinite(high)
        a = np.where(finite, low + (y + 1.0) * 0.5 * (np.where(finite, high, 0) - np.where(finite, low, 0)), y)
        return a.reshape(shape)

    def act(self, observation):
        """The action for one observation (advances a Jordan network's context; call
        ``reset()`` at each episode start)."""
        obs = np.ascontiguousarray(observation, dtype=np.float64).reshape(-1)
        if self.obs_norm is not None:
            obs = (obs - self.obs_norm[0]) / self.obs_norm[1]
        return self._action(self._c.act(obs))

    def episode(self, env, seed):
        """One episode on `env` from ``reset(seed=seed)``: its return."""
        obs, _ = env.reset(seed=seed)
        self.reset()
        total = 0.0
        while True:
            obs, r, terminated, truncated, _ = env.step(self.act(obs))
            total += float(r)
            if terminated or truncated:
                return total

    def evaluate(self, episodes=100, seed=None, env=None):
        """Mean return of `episodes` fresh episodes from seeds ``seed``, ``seed + 1``, …
        (default: the training seed, as ``pgpe eval``), on `env` or a new environment of
        ``env_id``."""
        env = env if env is not None else _make(self.env_id, self.env_kwargs)
        seed = self.seed if seed is None else seed
        returns = [self.episode(env, int(seed) + e) for e in range(int(episodes))]
        return float(np.mean(returns))


# ---------------------------------------------------------------------------------------
# Saved files (the format of `pgpe train --save`)


def _env_record(env_id, env_kwargs, task):
    if task is not None:
        return dict(task.config)
    if isinstance(env_id, str):
        rec = {"kind": "gymnasium", "id": env_id}
        if env_kwargs:
            rec["kwargs"] = dict(env_kwargs)
        return rec
    raise ValueError("invalid value for `env_id`: a controller trained on a factory cannot be saved (no id)")


def _fold_obs_norm(policy, params, obs_dim, act_dim, norm):
    """The parameters of a controller on raw observations equal to `policy` with `params`
    on standardised ones (mean m, std s): the first affine layer (the linear map, or a
    Jordan network's hidden layer) gets W' = W/s on its observation columns and b' = b −
    W'·m, the rest keeps its values. A linear controller without bias has no offset to
    take the mean: ``ValueError`` naming ``obs_norm``."""
    mean, std = (np.ascontiguousarray(x, dtype=np.float64) for x in norm)
    c = _pgpe.Controller(json.dumps(policy), obs_dim, act_dim, np.ascontiguousarray(params, dtype=np.float64))
    return c.fold_obs_norm(mean, std)


def load(path, env_id=None):
    """A controller from a file of ``save`` or ``pgpe train --save``."""
    with open(os.fspath(path), encoding="utf-8") as f:
        saved = json.load(f)
    env_rec = saved["env"]
    kwargs = {}
    if env_id is None:
        if env_rec.get("kind") == "gymnasium":
            env_id, kwargs = env_rec["id"], env_rec.get("kwargs", {})
        else:
            from .envs import ENV_IDS

            by_kind = {v: k for k, v in ENV_IDS.items()}
            env_id = by_kind[env_rec["kind"]]
            kwargs = {k: v for k, v in env_rec.items() if k != "kind"}
    env = _make(env_id, kwargs)
    obs_dim, act_dim, mapping = _dims(env)
    task = _pgpe_task(env)
    c = Controller(saved["policy"], saved["center"], env_id, mapping, obs_dim, act_dim, env_kwargs=kwargs, raw=task is not None, seed=saved.get("seed", 0))
    c.saved = saved
    return c


# ---------------------------------------------------------------------------------------
# Training


class TrainResult:
    """What ``train`` returns: ``history`` (one dict per generation: episodes,
    mean_return, best_return, mean_sigma), ``center``, ``controller``, ``seed``,
    ``episodes`` and ``final_mean``; ``save(path)`` writes the ``pgpe train --save``
    file."""

    def __init__(self, history, center, controller, seed, episodes, final_mean, env_record):
        self.history = history
        self.center = center
        self.controller = controller
        self.seed = seed
        self.episodes = episodes
        self.final_mean = final_mean
        self._env_record = env_record

    def history_array(self, key):
        """One column of the history as an array (``"mean_return"``, …)."""
        return np.array([h[key] for h in self.history], dtype=np.float64)

    def save(self, path):
        """Writes the controller as ``pgpe train --save`` does (pretty JSON); with
        ``obs_norm`` the normalisation folded into its first layer (``ValueError`` naming
        ``obs_norm`` for a linear controller without bias)."""
        if self._env_record is None:
            raise ValueError("invalid value for `env_id`: a controller trained on a factory cannot be saved (no id)")
        c = self.controller
        center = self.center
        if c.obs_norm is not None:
            center = _fold_obs_norm(c.policy, center, c.obs_dim, c.act_dim, c.obs_norm)
        saved = {
            "env": self._env_record,
            "policy": c.policy,
            "seed": self.seed,
            "run": 0,
            "center": [float(x) for x in center],
            "final_mean": self.final_mean if math.isfinite(self.final_mean) else None,
            "episodes": self.episodes,
        }
        tmp = os.fspath(path) + ".tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(json.dumps(saved, indent=2) + "\n")
        os.replace(tmp, path)


class _RunningNorm:
    """Running mean and variance of observations (Welford), merged per generation."""

    def __init__(self, dim):
        self.n, self.mean, self.m2 = 0, np.zeros(dim), np.zeros(dim)

    def add(self, n, mean, m2):
        if n == 0:
            return
        tot = self.n + n
        d = mean - self.mean
        self.mean = self.mean + d * n / tot
        self.m2 = self.m2 + m2 + d * d * self.n * n / tot
        self.n = tot

    def frozen(self):
        std = np.sqrt(self.m2 / max(self.n - 1, 1))
        return self.mean.copy(), np.where(std > 1e-8, std, 1.0)


def _play(controller, env, seed, collect):
    """One training episode: its return and, with `collect`, the observation statistics."""
    obs, _ = env.reset(seed=seed)
    controller.reset()
    total, n, mean, m2 = 0.0, 0, None, None
    while True:
        if collect:
            x = np.asarray(obs, dtype=np.float64).reshape(-1)
            n += 1
            if mean is None:
                mean, m2 = x.copy(), np.zeros_like(x)
            else:
                d = x - mean
                mean += d / n
                m2 += d * (x - mean)
        obs, r, terminated, truncated, _ = env.step(controller.act(obs))
        total += float(r)
        if terminated or truncated:
            return total, (n, mean, m2)


def _window_mean(recent):
    """The mean of the last returns summed newest first, one addition at a time, as the
    Rust curve does (so the saved ``final_mean`` is the same number)."""
    total = 0.0
    for r in reversed(recent):
        total += r
    return total / len(recent)


_WORKER = {}


def _worker_init(env_id, env_kwargs, policy, obs_dim, act_dim, mapping, raw):
    env = _make(env_id, env_kwargs)
    _WORKER["env"] = env
    _WORKER["c"] = Controller(policy, np.zeros(_pgpe.Controller(json.dumps(policy), obs_dim, act_dim).num_params), env_id, mapping, obs_dim, act_dim, env_kwargs=env_kwargs, raw=raw)


def _worker_play(job):
    params, seed, norm, collect = job
    c = _WORKER["c"]
    c._c.set_params(list(params))
    c.obs_norm = norm
    return _play(c, _WORKER["env"], seed, collect)


class _Bar:
    """A one-line progress bar on a terminal (stderr)."""

    def __init__(self, total, enabled):
        self.total, self.enabled, self.t0, self.last = total, enabled, time.monotonic(), 0.0

    def update(self, done, mean, best):
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.last < 0.1 and done < self.total:
            return
        self.last = now
        frac = min(done / self.total, 1.0)
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        sys.stderr.write(f"\r[{bar}] {done}/{self.total} episodes  mean {mean:9.2f}  best {best:9.2f}  {now - self.t0:6.1f}s")
        if done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def train(
    env_id,
    *,
    episodes,
    seed=0,
    policy=None,
    hidden=None,
    workers=1,
    obs_norm=False,
    preset="paper",
    strategy="pgpe",
    init="normal",
    window=50,
    progress=None,
    env_kwargs=None,
    callback=None,
    **fields,
):
    """Trains a controller with PGPE on the Gymnasium environment `env_id` (an id or a
    factory) for `episodes` episodes; `fields` are the strategy's settings (as
    ``pgpe.PGPE``; ``strategy="spsa"`` or ``"es"`` for the paper's comparison methods).
    ``progress`` (default: when stderr is a terminal) shows a bar; ``callback(record,
    strategy)``, if given, sees each generation's history record and the strategy after
    its tell. Returns a ``TrainResult``."""
    if not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError("invalid value for `episodes`: must be a positive integer")
    if not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError("invalid value for `workers`: must be a positive integer")
    if not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError("invalid value for `window`: must be a positive integer")
    env = _make(env_id, env_kwargs)
    obs_dim, act_dim, mapping = _dims(env)
    task = _pgpe_task(env)
    # a `pgpe/` task takes the controller's output as it is (it clips), as in Rust, so
    # that a saved file means the same to `pgpe eval`
    raw = task is not None
    spec = _policy_spec(policy, hidden, mapping[0] == "argmax", task if policy is None else None)
    probe = _pgpe.Controller(json.dumps(spec), obs_dim, act_dim)
    run_seed = derive_run_seed(int(seed), 0)
    center = init_params(run_seed, probe.num_params, init)
    kinds = {"pgpe": PGPE, "spsa": SPSA, "es": ES}
    if strategy not in kinds:
        raise ValueError(f"invalid value for `strategy`: {strategy!r} (one of {', '.join(kinds)})")
    if strategy == "pgpe":
        fields["preset"] = preset
    elif preset != "paper":
        raise ValueError("invalid value for `preset`: presets are PGPE's")
    strategy = kinds[strategy](center, seed=run_seed, **fields)
    controller = Controller(spec, center, env_id, mapping, obs_dim, act_dim, env_kwargs=env_kwargs, raw=raw, seed=int(seed))
    norm = _RunningNorm(obs_dim) if obs_norm else None
    bar = _Bar(int(episodes), sys.stderr.isatty() if progress is None else bool(progress))
    pool = None
    if workers > 1:
        import multiprocessing

        pool = multiprocessing.get_context("spawn").Pool(
            int(workers), initializer=_worker_init, initargs=(env_id, env_kwargs, spec, obs_dim, act_dim, mapping, raw)
        )
    history, recent, seen, best = [], [], 0, -math.inf
    try:
        while seen < episodes:
            pop = strategy.ask()
            n = len(pop)
            seeds = [derive_episode_seed(run_seed, seen + i) for i in range(n)]
            frozen = norm.frozen() if norm is not None else None
            if pool is not None:
                played = pool.map(_worker_play, [(pop[i], seeds[i], frozen, norm is not None) for i in range(n)])
            else:
                played = []
                controller.obs_norm = frozen
                for i in range(n):
                    controller._c.set_params(list(pop[i]))
                    played.append(_play(controller, env, seeds[i], norm is not None))
            returns = np.array([p[0] for p in played], dtype=np.float64)
            if not np.all(np.isfinite(returns)):
                bad = int(np.flatnonzero(~np.isfinite(returns))[0])
                raise ValueError(f"non-finite episode return {returns[bad]} in episode {seen + bad}")
            if norm is not None:
                for _, stats in played:
                    norm.add(*stats)
            strategy.tell(returns)
            seen += n
            best = max(best, float(returns.max()))
            recent.extend(returns.tolist())
            del recent[: max(len(recent) - int(window), 0)]
            sigma = strategy.stdev
            history.append(
                {
                    "episodes": seen,
                    "mean_return": float(returns.mean()),
                    "best_return": float(returns.max()),
                    "mean_sigma": float(np.mean(sigma)) if sigma is not None else math.nan,
                }
            )
            bar.update(seen, _window_mean(recent), best)
            if callback is not None:
                callback(history[-1], strategy)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    center = strategy.center
    controller._c.set_params(list(center))
    controller.obs_norm = norm.frozen() if norm is not None else None
    final_mean = _window_mean(recent)
    record = _env_record(env_id, env_kwargs, task) if (isinstance(env_id, str) or task is not None) else None
    return TrainResult(history, center, controller, int(seed), seen, final_mean, record)
