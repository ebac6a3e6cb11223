"""PGPE (Sehnke et al. 2010) from Python: the Rust library `pgpe` on NumPy and Gymnasium.

* ``pgpe.PGPE(center, *, seed=0, preset="paper", dtype=np.float64, minimize=False,
  **fields)``: ask/tell on NumPy arrays, every field of the Rust ``PgpeConfig`` a
  keyword (``pgpe.strategy_defaults("pgpe")`` lists them with their defaults).
  ``pgpe.SPSA`` and ``pgpe.ES`` (the paper's comparison methods), ``pgpe.SNES`` and
  ``pgpe.CMAES`` under the same interface.
* ``pgpe.gym.train(env_id, *, episodes, …)``: PGPE on any Gymnasium environment.
* ``pgpe.envs``: the paper's tasks as Gymnasium environments (``pgpe/ShipSteering-v0``,
  …), registered when Gymnasium is installed.
* ``pgpe.run_experiment(path_or_dict, out=None, runs=None)``: an experiment file of
  ``pgpe run`` (a ``[curriculum]`` one too), its curves as NumPy arrays.
"""

import json
import os

import numpy as np

from . import _pgpe
from ._common import settings_json
from ._pgpe import __version__, derive_episode_seed, derive_run_seed, init_params

__all__ = [
    "PGPE",
    "SPSA",
    "ES",
    "SNES",
    "CMAES",
    "Strategy",
    "strategy_defaults",
    "run_experiment",
    "ExperimentResult",
    "CurriculumResult",
    "PhaseResult",
    "derive_episode_seed",
    "derive_run_seed",
    "init_params",
    "make_controller",
    "__version__",
]


def make_controller(policy, obs_dim, act_dim, params=None):
    """A controller of the library (``policy``: a dict of the saved-file format, e.g.
    ``{"kind": "linear", "bias": True, "output": "tanh"}``) for `obs_dim` observations and
    `act_dim` outputs: ``act(obs)`` writes F_θ(obs), ``set_params``, ``reset``,
    ``num_params``."""
    p = None if params is None else np.ascontiguousarray(params, dtype=np.float64)
    return _pgpe.Controller(settings_json(policy), int(obs_dim), int(act_dim), p)


def strategy_defaults(kind="pgpe", **fields):
    """The resolved settings of strategy `kind` with `fields` applied (a dict, as ``pgpe
    list`` shows them; a ``preset`` is resolved into its field values)."""
    return json.loads(_pgpe.strategy_defaults(kind, settings_json(fields)))


class Strategy:
    """A parameter-space strategy of the Rust library, asked and told NumPy arrays.

    ``ask()`` returns a ``(popsize, dim)`` array of candidates (float64, or float32 with
    ``numbers="f32"``); ``tell(fitness)`` takes one value per candidate in ask order and
    maximises it (the paper's convention) unless ``minimize=True``. The generator is the
    one a Rust ``Run`` with the same seed gives its strategy, so the arrays equal the Rust
    library's bit for bit.
    """

    kind = None

    def __init__(self, center, *, seed=0, minimize=False, **fields):
        if self.kind is None:
            raise TypeError("use pgpe.PGPE, pgpe.SPSA, pgpe.ES, pgpe.SNES or pgpe.CMAES")
        if isinstance(center, (int, np.integer)) and not isinstance(center, bool):
            center = np.zeros(int(center))
        center = np.ascontiguousarray(center, dtype=np.float64)
        if center.ndim != 1:
            raise ValueError("invalid value for `center`: must be one-dimensional")
        if not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
            raise ValueError("invalid value for `seed`: must be an integer in [0, 2**64)")
        self._s = _pgpe.Strategy(self.kind, center, int(seed), settings_json(fields), bool(minimize))
        self._config = json.loads(self._s.config_json())

    def ask(self):
        """The next generation's candidates, a new ``(popsize, dim)`` array."""
        return self._s.ask()

    def tell(self, fitness):
        """Learns from one fitness per candidate of the last ``ask``, in the same order."""
        self._s.tell(np.ascontiguousarray(fitness, dtype=np.float64).reshape(-1))

    @property
    def center(self):
        """The centre of the search μ (a copy)."""
        return self._s.center

    @property
    def stdev(self):
        """The standard deviations σ (a copy), or None for a strategy without them."""
        return self._s.stdev

    @property
    def popsize(self):
        """Candidates per generation."""
        return self._s.popsize

    @property
    def dim(self):
        """Parameters per candidate."""
        return self._s.dim

    @property
    def seed(self):
        """The seed the generator derives from."""
        return self._s.seed

    @property
    def config(self):
        """The resolved settings (a dict, preset applied)."""
        return dict(self._config)

    def state_dict(self):
        """The complete state (settings, μ, σ, baseline, optimiser moments, the last ask,
        the generator) as the JSON text of a Rust run checkpoint file (``{"format",
        "tool", "checksum", "state"}``); ``load_state_dict`` of it continues bit for bit.
        Keep it as text: the checksum covers the state's exact characters."""
        return self._s.state_json()

    def load_state_dict(self, state):
        """Replaces the whole state with one from ``state_dict`` (text, or bytes; a
        checkpoint of the same strategy kind)."""
        if isinstance(state, (bytes, bytearray)):
            state = state.decode("utf-8")
        if not isinstance(state, str):
            raise TypeError("load_state_dict takes the text state_dict() returned")
        self._s.load_state_json(state)
        self._config = json.loads(self._s.config_json())

    def stats(self):
        """Mean σ, baseline, best return and effective sample size (None where absent)."""
        keys = ("mean_sigma", "baseline", "best", "ess")
        return dict(zip(keys, self._s.stats()))

    def __repr__(self):
        return f"{type(self).__name__}(dim={self.dim}, popsize={self.popsize}, seed={self.seed})"


class PGPE(Strategy):
    """The paper's PGPE with every device a keyword (``learning_rate``, ``sigma_init``,
    ``samples``, ``shaping``, ``optimizer``, …: the fields of the Rust ``PgpeConfig``,
    same names and defaults). ``preset`` is ``"paper"``, ``"pybrain"`` or ``"clipup"``;
    ``dtype=np.float32`` means ``numbers="f32"`` (with ``noise="counter"``, which it
    needs)."""

    kind = "pgpe"

    def __init__(self, center, *, seed=0, preset="paper", dtype=np.float64, minimize=False, **fields):
        dt = np.dtype(dtype)
        if dt == np.float32:
            fields.setdefault("numbers", "f32")
            fields.setdefault("noise", "counter")
        elif dt != np.float64:
            raise ValueError(f"invalid value for `dtype`: {dt} (float64 or float32)")
        super().__init__(center, seed=seed, minimize=minimize, preset=preset, **fields)


class SPSA(Strategy):
    """SPSA (Spall 1998, Eq. 16) and its Section 4.1 variants; the Rust ``SpsaConfig``'s
    fields as keywords."""

    kind = "spsa"


class ES(Strategy):
    """Evolution strategies of Section 4.2 (Original, Derandom, Gradient); the Rust
    ``EsConfig``'s fields as keywords."""

    kind = "es"


class SNES(Strategy):
    """Separable natural evolution strategy (Schaul et al. 2011), PGPE's closest
    relative; the Rust ``SnesConfig``'s fields as keywords."""

    kind = "snes"


class CMAES(Strategy):
    """CMA-ES (Hansen's tutorial, positive weights); the Rust ``CmaEsConfig``'s fields as
    keywords."""

    kind = "cmaes"


class ExperimentResult:
    """What ``run_experiment`` returns: ``labels``; ``curves[label]`` with ``episodes``,
    ``mean``, ``std`` (NumPy arrays) and ``runs``; ``evaluated[label]``, the same for the
    held-out evaluations of the centre when the experiment sets ``eval_every`` (empty
    otherwise); ``runs``, a list of dicts (arm, run, seed, ``grid``, ``values``,
    ``eval_grid``, ``eval_values``, ``final_center`` as arrays, ``best_return``,
    ``episodes``)."""

    def __init__(self, data):
        self.labels = list(data["labels"])
        self.curves = {c["label"]: _curve(c) for c in data["curves"]}
        self.evaluated = {c["label"]: _curve(c) for c in data.get("evaluated", [])}
        self.runs = []
        for r in data["runs"]:
            h = r["history"]
            self.runs.append(
                {
                    "arm": r["arm"],
                    "run": h["run"],
                    "seed": h["seed"],
                    "grid": np.asarray(h["grid"], dtype=np.int64),
                    "values": np.asarray(_floats(h["values"]), dtype=np.float64),
                    "eval_grid": np.asarray(h.get("eval_grid", []), dtype=np.int64),
                    "eval_values": np.asarray(_floats(h.get("eval_values", [])), dtype=np.float64),
                    "best_return": _floats([h["best_return"]])[0],
                    "episodes": h["episodes"],
                    "final_center": np.asarray(_floats(h["final_center"]), dtype=np.float64),
                }
            )

    def values(self, label):
        """The per-run curve values of arm `label`, a ``(runs, grid points)`` array."""
        arm = self.labels.index(label)
        return np.array([r["values"] for r in self.runs if r["arm"] == arm])

    def __repr__(self):
        return f"ExperimentResult(labels={self.labels}, runs={len(self.runs)})"


def _curve(c):
    """One curve of the JSON as arrays."""
    return {
        "episodes": np.asarray(c["episodes"], dtype=np.int64),
        "mean": np.asarray(_floats(c["mean"]), dtype=np.float64),
        "std": np.asarray(_floats(c["std"]), dtype=np.float64),
        "runs": c["runs"],
    }


def _floats(xs):
    """JSON floats with the library's spellings of non-finite values read back."""
    special = {"NaN": np.nan, "inf": np.inf, "-inf": -np.inf, None: np.nan}
    return [special[x] if (x is None or isinstance(x, str)) else x for x in xs]


class PhaseResult(ExperimentResult):
    """One phase of a ``CurriculumResult``: an ``ExperimentResult`` of that phase alone
    (``labels``, ``curves``, ``runs``, ``values(label)``: what ``OUT/phaseP/`` holds) with
    ``phase`` (``env.phase``), ``name`` (``"NAME phase P"``) and, per arm label,
    ``success[label]`` and ``held[label]``: each run's rate in [0, 1] over the test
    episodes of the phase, a ``(runs,)`` array in run order."""

    def __init__(self, data):
        super().__init__(data)
        self.phase = data["phase"]
        self.name = data["name"]
        self.success = {label: np.asarray(r, dtype=np.float64) for label, r in zip(self.labels, data["success"])}
        self.held = {label: np.asarray(r, dtype=np.float64) for label, r in zip(self.labels, data["held"])}

    def __repr__(self):
        return f"PhaseResult(phase={self.phase}, labels={self.labels}, runs={len(self.runs)})"


class CurriculumResult:
    """What ``run_experiment`` returns for a file with a ``[curriculum]`` table:
    ``labels``; ``curves[label]`` through all phases end to end (the ``curves.csv`` of
    the output folder: phase k's grid points shifted by k budgets, so ``episodes``,
    ``mean`` and ``std`` hold phases × grid points values, and ``runs``); ``phases``,
    one ``PhaseResult`` per phase in training order; ``success_rates(label)`` and
    ``held_rates(label)``, ``(phases, runs)`` arrays."""

    def __init__(self, data):
        self.labels = list(data["labels"])
        self.curves = {c["label"]: _curve(c) for c in data["curves"]}
        self.phases = [PhaseResult(p) for p in data["phases"]]

    def success_rates(self, label):
        """Each run's success rate at the end of each phase, a ``(phases, runs)`` array."""
        return np.array([p.success[label] for p in self.phases])

    def held_rates(self, label):
        """Each run's held-at-the-end rate at the end of each phase, ``(phases, runs)``."""
        return np.array([p.held[label] for p in self.phases])

    def __repr__(self):
        return f"CurriculumResult(labels={self.labels}, phases={[p.phase for p in self.phases]})"


def run_experiment(path_or_dict, out=None, runs=None):
    """Runs an experiment of ``pgpe run`` (a TOML file path, or the same table as a
    dict) on all cores, into the folder `out` if given (the files of ``pgpe run
    --out``), with `runs` runs per arm if given; returns an ``ExperimentResult``, or for
    a ``[curriculum]`` table (a ``"curriculum"`` key of a dict) the grasping curriculum
    as ``pgpe run`` plays it, a ``CurriculumResult``."""
    if isinstance(path_or_dict, dict):
        text, fmt = settings_json(path_or_dict), "json"
    else:
        with open(os.fspath(path_or_dict), encoding="utf-8") as f:
            text, fmt = f.read(), "toml"
    if runs is not None and (not isinstance(runs, (int, np.integer)) or runs < 1):
        raise ValueError("invalid value for `runs`: must be a positive integer")
    out = None if out is None else os.fspath(out)
    data = json.loads(_pgpe.run_experiment_text(text, fmt, out, runs))
    return CurriculumResult(data) if "phases" in data else ExperimentResult(data)


try:  # the paper's tasks under the `pgpe/` namespace, when Gymnasium is installed
    from . import envs as _envs

    _envs.register_all()
except ImportError:  # pragma: no cover - Gymnasium is optional
    pass
