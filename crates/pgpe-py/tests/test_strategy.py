"""Ask/tell on NumPy: shapes, dtypes, determinism, and errors that name the field."""

import json

import numpy as np
import pytest

import pgpe


def quadratic(x):
    return -((x - 1.0) ** 2).sum(axis=1)


def test_ask_shapes_and_dtypes():
    s = pgpe.PGPE(np.zeros(7), samples=6)
    x = s.ask()
    assert x.shape == (6, 7) and x.dtype == np.float64 and s.popsize == 6 and s.dim == 7
    # symmetric pairs μ ± ε around μ = 0
    np.testing.assert_array_equal(x[0::2], -x[1::2])
    s32 = pgpe.PGPE(np.zeros(7), samples=6, dtype=np.float32)
    y = s32.ask()
    assert y.shape == (6, 7) and y.dtype == np.float32
    assert s32.config["numbers"] == "f32" and s32.config["noise"] == "counter"
    assert pgpe.SPSA(np.zeros(3)).ask().shape[1] == 3
    assert pgpe.ES(np.zeros(3)).ask().shape[1] == 3
    assert pgpe.PGPE(4).dim == 4


def test_center_and_stdev_start_where_the_settings_say():
    s = pgpe.PGPE(np.array([1.0, -2.0]), sigma_init=0.5)
    np.testing.assert_array_equal(s.center, [1.0, -2.0])
    np.testing.assert_array_equal(s.stdev, [0.5, 0.5])
    assert pgpe.SPSA(np.zeros(2)).stdev is None


def test_pgpe_learns_a_quadratic():
    s = pgpe.PGPE(np.zeros(3), seed=1)
    for _ in range(300):
        x = s.ask()
        s.tell(quadratic(x))
    assert np.all(np.abs(s.center - 1.0) < 0.3)


def test_minimize_tells_the_negated_fitness():
    a, b = pgpe.PGPE(np.zeros(3), seed=5), pgpe.PGPE(np.zeros(3), seed=5, minimize=True)
    for _ in range(20):
        x, y = a.ask(), b.ask()
        np.testing.assert_array_equal(x, y)
        a.tell(quadratic(x))
        b.tell(-quadratic(y))
    np.testing.assert_array_equal(a.center, b.center)
    np.testing.assert_array_equal(a.stdev, b.stdev)


@pytest.mark.parametrize("kw", [{}, {"dtype": np.float32}, {"preset": "clipup"}, {"sampling": "super_symmetric", "samples": 8}])
def test_the_same_seed_gives_the_same_arrays(kw):
    def trace(seed):
        s = pgpe.PGPE(np.zeros(5), seed=seed, **kw)
        out = []
        for _ in range(10):
            x = s.ask()
            out.append(x.copy())
            s.tell(quadratic(x.astype(np.float64)))
        return out, s.center

    (a, ca), (b, cb), (c, _) = trace(3), trace(3), trace(4)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(ca, cb)
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize(
    "field, value",
    [
        ("learning_rate", -1.0),
        ("learning_rate", "fast"),
        ("sigma_init", 0.0),
        ("samples", 3),
        ("samples", -2),
        ("shaping", "nope"),
        ("baseline", "nope"),
        ("optimizer", 3),
        ("momentum", 1.5),
        ("sigma_min", -1.0),
        ("sigma_max_change", 2.0),
        ("reuse_window", 0),
        ("numbers", "f16"),
        ("population", "streamed"),
        ("preset", "nope"),
        ("no_such_field", 1),
    ],
)
def test_bad_values_raise_value_error_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"`{field}`"):
        pgpe.PGPE(np.zeros(3), **{field: value})


def test_combinations_name_the_field_the_library_names():
    with pytest.raises(ValueError, match="`numbers`"):
        pgpe.PGPE(np.zeros(3), numbers="f32")  # needs noise = "counter"
    with pytest.raises(ValueError, match="`dtype`"):
        pgpe.PGPE(np.zeros(3), dtype=np.int32)
    with pytest.raises(ValueError, match="`center`"):
        pgpe.PGPE(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="`center`"):
        pgpe.PGPE(np.zeros(0))
    with pytest.raises(ValueError, match="`seed`"):
        pgpe.PGPE(np.zeros(2), seed=-1)
    with pytest.raises(ValueError, match="`kind`"):
        pgpe._pgpe.Strategy("reinforce", np.zeros(2), 0, "{}", False)


def test_tell_errors():
    s = pgpe.PGPE(np.zeros(2))
    with pytest.raises(RuntimeError, match="before ask"):
        s.tell([0.0, 0.0])
    s.ask()
    with pytest.raises(ValueError, match="2 candidates"):
        s.tell([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="non-finite"):
        s.tell([0.0, np.nan])
    s.tell([1.0, 0.0])  # the failed tells changed nothing


def test_strategy_defaults_list_every_field():
    d = pgpe.strategy_defaults("pgpe")
    assert d["kind"] == "pgpe" and d["learning_rate"] == 0.2 and d["samples"] == 2
    c = pgpe.strategy_defaults("pgpe", preset="clipup")
    assert c["optimizer"] == "clip_up" or c["optimizer"] != d["optimizer"]


def test_f32_candidates_are_read_only_and_tell_gives_the_same_bits_either_way():
    a = pgpe.PGPE(np.zeros(6), seed=2, samples=4, dtype=np.float32)
    b = pgpe.PGPE(np.zeros(6), seed=2, samples=4, dtype=np.float32)
    for _ in range(5):
        x, y = a.ask(), b.ask()
        assert not x.flags.writeable
        with pytest.raises(ValueError):
            x[0, 0] = 1.0
        y.setflags(write=True)  # b's tell regenerates the pairs instead of reading them
        f = quadratic(x.astype(np.float64))
        a.tell(f)
        b.tell(f)
    np.testing.assert_array_equal(a.center, b.center)
    np.testing.assert_array_equal(a.stdev, b.stdev)


@pytest.mark.parametrize(
    "make",
    [
        lambda: pgpe.PGPE(np.zeros(4), seed=3, samples=4),
        lambda: pgpe.PGPE(np.zeros(4), seed=3, preset="clipup", dtype=np.float32),
        lambda: pgpe.PGPE(np.zeros(4), seed=3, optimizer="adam", sampling="plain", samples=3, reuse_window=3),
        lambda: pgpe.SPSA(np.zeros(4), seed=3),
        lambda: pgpe.ES(np.zeros(4), seed=3),
        lambda: pgpe.SNES(np.zeros(4), seed=3),
        lambda: pgpe.CMAES(np.zeros(4), seed=3),
    ],
)
def test_state_dict_round_trip_resumes_bitwise(make):
    def steps(s, k):
        out = []
        for _ in range(k):
            x = s.ask()
            out.append(x.copy())
            s.tell(quadratic(np.asarray(x, dtype=np.float64)))
        return out

    whole = make()
    steps(whole, 7)
    rest_whole = steps(whole, 5)

    first = make()
    steps(first, 7)
    state = first.state_dict()
    assert json.loads(state)["format"] == 1
    resumed = make()  # a fresh object of the same kind, state replaced
    resumed.load_state_dict(state)
    rest = steps(resumed, 5)
    for x, y in zip(rest, rest_whole):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(resumed.center, whole.center)


def test_state_dict_between_ask_and_tell_and_its_errors():
    a = pgpe.PGPE(np.zeros(3), seed=9)
    x = a.ask()
    b = pgpe.PGPE(np.zeros(3), seed=1)
    b.load_state_dict(a.state_dict())
    a.tell(quadratic(x))
    b.tell(quadratic(x))
    np.testing.assert_array_equal(a.center, b.center)
    text = a.state_dict()
    assert '"mu":[' in text
    with pytest.raises(ValueError, match="checksum"):
        b.load_state_dict(text.replace('"mu":[', '"mu":[1.5,', 1))
    with pytest.raises(ValueError, match="`kind`"):
        pgpe.SPSA(np.zeros(3)).load_state_dict(text)
    with pytest.raises(TypeError):
        b.load_state_dict(json.loads(text))
