"""Malformed arrays to the crowd API (``heronav.crowd.orca_velocities`` and ``Crowd``): NaN,
wrong shapes, non-positive radii and mismatched lengths each give a ``ValueError`` naming the
argument."""

import warnings

import numpy as np
import pytest

from heronav.crowd import Crowd, orca_velocities, step

ARGS = ("positions", "velocities", "pref_velocities", "radii", "max_speeds")
N = 4


def _agents() -> list[np.ndarray]:
    """Four agents' valid ``orca_velocities`` arguments, seeded."""
    rng = np.random.default_rng(0)
    return [
        rng.uniform(-2, 2, (N, 2)),
        rng.uniform(-1, 1, (N, 2)),
        rng.uniform(-1, 1, (N, 2)),
        np.full(N, 0.3),
        np.ones(N),
    ]


# argument -> (spoiled value, words the message must hold after "<argument>: ")
SPOILED = {
    "positions": [
        (np.full((N, 2), np.nan), "expected finite values, found nan"),
        (np.array([[0, 0], [1, np.inf], [2, 2], [3, 3]]), "found inf at index (1, 1)"),
        (np.zeros(2 * N), "expected shape (N, 2) or (E, N, 2), got (8,)"),
        (np.zeros((N, 3)), "got (4, 3)"),
        (np.zeros((1, 1, N, 2)), "got (1, 1, 4, 2)"),
        (0.0, "got ()"),
    ],
    "velocities": [
        (np.full((N, 2), -np.inf), "expected finite values, found -inf"),
        (np.zeros((N - 1, 2)), "expected shape (4, 2) (like positions), got (3, 2)"),
        (np.zeros((N, 2, 1)), "got (4, 2, 1)"),
    ],
    "pref_velocities": [
        (np.array([[np.nan, 0]] * N), "expected finite values, found nan at index (0, 0)"),
        (np.zeros((2, N)), "expected shape (4, 2) (like positions), got (2, 4)"),
    ],
    "radii": [
        (np.zeros(N), "expected finite radii > 0, found 0.0 at index (0,)"),
        (np.array([0.3, -0.1, 0.3, 0.3]), "found -0.1 at index (1,)"),
        (np.array([0.3, 0.3, np.nan, 0.3]), "found nan at index (2,)"),
        (np.full(N, np.inf), "found inf"),
        (np.full(N - 1, 0.3), "expected shape (4,) (one per agent of positions (4, 2)), got (3,)"),
        (np.full(N + 1, 0.3), "got (5,)"),
        (0.3, "got ()"),
    ],
    "max_speeds": [
        (np.full(N, -1.0), "expected finite speeds >= 0, found -1.0"),
        (np.full(N, np.nan), "found nan"),
        (np.ones((N, 1)), "expected shape (4,)"),
    ],
}
CASES = [(arg, i) for arg in ARGS if arg in SPOILED for i in range(len(SPOILED[arg]))]


@pytest.mark.parametrize(("arg", "i"), CASES, ids=[f"{a}-{i}" for a, i in CASES])
def test_a_spoiled_argument_is_named(arg, i):
    value, words = SPOILED[arg][i]
    args = _agents()
    args[ARGS.index(arg)] = value
    with pytest.raises(ValueError) as err:
        orca_velocities(*args, None)
    msg = str(err.value)
    assert type(err.value) is ValueError and msg.startswith(f"{arg}: "), msg
    assert words in msg, (words, msg)


@pytest.mark.parametrize(
    ("name", "value", "words"),
    [
        ("responsibility", np.full((N, N), 1.5), "expected values in [0, 1], found 1.5"),
        ("responsibility", np.full((N, N), np.nan), "found nan"),
        ("responsibility", np.full((N - 1, N), 0.5), "expected shape (4, 4)"),
        ("active", np.ones(N - 1, bool), "expected shape (4,)"),
        ("visible", np.ones((N, 1), bool), "expected shape (4,)"),
    ],
)
def test_a_spoiled_optional_argument_is_named(name, value, words):
    with pytest.raises(ValueError) as err:
        orca_velocities(*_agents(), None, **{name: value})
    assert str(err.value).startswith(f"{name}: ") and words in str(err.value), str(err.value)


def _crowd_kw() -> dict:
    pos = _agents()[0]
    return {"positions": pos, "goals": -pos}


CROWD_SPOILED = [
    ("positions", np.full((N, 2), np.nan), "positions: expected finite values"),
    ("positions", np.zeros(N), "positions: expected shape (N, 2) or (E, N, 2)"),
    ("goals", np.full((N, 2), np.inf), "goals: expected finite values of shape (4, 2)"),
    ("goals", np.zeros((N + 1, 2)), "goals: expected finite values of shape (4, 2), got (5, 2)"),
    ("radii", 0.0, "radii: expected finite radii > 0, found 0.0"),
    ("radii", -0.3, "radii: expected finite radii > 0, found -0.3"),
    ("radii", np.nan, "radii: expected finite radii > 0, found nan"),
    ("radii", None, "radii: expected finite radii > 0, found nan"),
    ("max_speeds", -1.0, "max_speeds: expected finite speeds >= 0"),
    ("pref_speeds", np.inf, "pref_speeds: expected finite speeds >= 0"),
    ("velocities", np.zeros((N, 3)), "velocities: expected shape (4, 2)"),
    ("responsibility", np.full((N, N), -0.5), "responsibility: expected values in [0, 1]"),
    ("active", np.ones(N + 2, bool), "active: expected shape (4,)"),
    ("params", "fast", "params must be an OrcaParams, got str"),
    ("obstacles", "walls", "obstacles[0] must be an ObstacleSet, got str"),
]


@pytest.mark.parametrize(("name", "value", "words"), CROWD_SPOILED)
def test_a_spoiled_crowd_argument_is_named(name, value, words):
    kw = _crowd_kw()
    kw[name] = value
    with pytest.raises(ValueError) as err:
        Crowd(**kw)
    assert words in str(err.value), str(err.value)


@pytest.mark.parametrize("n_steps", [0, -1])
def test_a_non_positive_step_count_is_named(n_steps):
    with pytest.raises(ValueError, match=rf"^n_steps: got {n_steps}, expected an integer >= 1$"):
        Crowd(**_crowd_kw()).step(n_steps)


def test_a_live_array_made_non_finite_is_caught_by_step_checked():
    crowd = Crowd(**_crowd_kw())
    crowd.positions[2, 1] = np.nan
    with pytest.raises(ValueError, match="positions, velocities and goals must stay finite"):
        crowd.step_checked()


NON_NUMERIC = [
    ("positions", np.full((N, 2), "x"), "expected real numbers, got an array of dtype <U1"),
    ("positions", [[0.0, 0.0], [1.0]] * 2, "a ragged sequence"),
    ("velocities", np.zeros((N, 2), complex) + 1j, "dtype complex128"),
    ("pref_velocities", np.array([[None, "a"]] * N), "dtype object"),
    ("radii", np.full(N, "0.3x"), "dtype <U4"),
    ("radii", np.full(N, "0.3"), "dtype <U3"),  # digits are text all the same
    ("radii", np.full(N, 0.3 + 0j), "dtype complex128"),  # numpy would keep the real part
    ("max_speeds", [[1.0], [1.0, 2.0]], "a ragged sequence"),
    ("max_speeds", np.full(N, b"1"), "dtype |S1"),
    ("max_speeds", np.full(N, np.datetime64("2024-01-01")), "dtype datetime64[D]"),
]


@pytest.mark.parametrize(("arg", "value", "words"), NON_NUMERIC)
@pytest.mark.parametrize("call", ["orca_velocities", "step"])
def test_a_non_numeric_argument_is_named(call, arg, value, words):
    args = _agents()
    args[ARGS.index(arg)] = value
    with warnings.catch_warnings():
        warnings.simplefilter("error", np.exceptions.ComplexWarning)  # numpy cutting values
        with pytest.raises(ValueError) as err:
            (orca_velocities if call == "orca_velocities" else step)(*args, None)
    msg = str(err.value)
    assert type(err.value) is ValueError and msg.startswith(f"{arg}: "), msg
    assert words in msg and "\n" not in msg, (words, msg)


@pytest.mark.parametrize(
    ("name", "value", "words"),
    [
        ("responsibility", np.full((N, N), "0.5"), "dtype <U3"),
        ("responsibility", np.full((N, N), 0.5j), "dtype complex128"),
        ("active", np.full(N, "yes"), "dtype <U3"),
        ("visible", [[True], [True, False]], "a ragged sequence"),
    ],
)
def test_a_non_numeric_optional_argument_is_named(name, value, words):
    with pytest.raises(ValueError) as err:
        orca_velocities(*_agents(), None, **{name: value})
    assert str(err.value).startswith(f"{name}: ") and words in str(err.value), str(err.value)


@pytest.mark.parametrize(
    ("arg", "value"),
    [
        ("radii", [0.3] * N),
        ("radii", (0.3,) * N),
        ("radii", np.full((N, 1), 0.3)[:, 0]),  # a view
        ("radii", np.full(2 * N, 0.3)[::2]),  # not contiguous
        ("max_speeds", np.ones(N, np.int64)),
        ("max_speeds", [1] * N),
        ("max_speeds", np.ones(N, np.float32)),
        ("max_speeds", np.array([1.0, 1, np.float64(1.0), True], dtype=object)),
    ],
)
def test_real_numbers_of_any_type_are_taken(arg, value):
    args = _agents()
    ref = orca_velocities(*args, None)
    args[ARGS.index(arg)] = value
    np.testing.assert_array_equal(orca_velocities(*args, None), ref)


@pytest.mark.parametrize("name", ["radii", "max_speeds", "pref_speeds"])
@pytest.mark.parametrize("length", [N - 1, N + 1, 0])
def test_a_crowd_per_agent_array_of_the_wrong_length_is_named(name, length):
    kw = _crowd_kw()
    kw[name] = np.full(length, 0.3)
    with pytest.raises(ValueError) as err:
        Crowd(**kw)
    msg = str(err.value)
    assert msg == (
        f"{name}: expected a number or shape (4,) (one per agent of positions (4, 2)), "
        f"got ({length},)"
    ), msg


def test_a_crowd_per_agent_array_is_taken_per_env_of_a_batch():
    pos = np.stack([_agents()[0], _agents()[0] + 10])
    crowd = Crowd(pos, -pos, radii=np.full(N, 0.25), max_speeds=np.ones((2, N)))
    crowd.step()
    assert np.isfinite(crowd.positions).all() and crowd.positions.shape == (2, N, 2)


@pytest.mark.parametrize(
    ("name", "value", "words"),
    [
        ("positions", np.full((N, 2), "x"), "positions: expected real numbers, got an array"),
        ("positions", np.zeros((N, 2)) + 1j, "positions: expected real numbers"),
        ("goals", np.full((N, 2), "x"), "goals: expected real numbers"),
        ("goals", [[0.0, 0.0], [1.0]] * 2, "goals: expected an array of real numbers"),
        ("velocities", np.zeros((N, 2), complex), "velocities: expected real numbers"),
        ("radii", "0.3", "radii: expected real numbers, got an array of dtype <U3"),
        ("radii", 0.3j, "radii: expected real numbers"),
        ("max_speeds", [[1.0], [1.0, 2.0]], "max_speeds: expected an array of real numbers"),
        ("pref_speeds", "fast", "pref_speeds: expected real numbers"),
        ("responsibility", np.full((N, N), 0.5j), "responsibility: expected real numbers"),
        ("active", np.full(N, "x"), "active: expected real numbers"),
    ],
)
def test_a_non_numeric_crowd_argument_is_named(name, value, words):
    kw = _crowd_kw()
    kw[name] = value
    with pytest.raises(ValueError) as err:
        Crowd(**kw)
    assert str(err.value).startswith(words), str(err.value)


@pytest.mark.parametrize("n_steps", ["x", 2.0, 1.5, None, [2], np.float64(3.0)])
def test_a_step_count_that_is_not_an_integer_is_named(n_steps):
    crowd = Crowd(**_crowd_kw())
    before = crowd.positions.copy()
    with pytest.raises(ValueError) as err:
        crowd.step(n_steps)
    assert str(err.value) == f"n_steps: got {n_steps!r}, expected an integer >= 1"
    np.testing.assert_array_equal(crowd.positions, before)
    crowd.step(np.int64(2))  # numpy integers are integers
    assert not np.array_equal(crowd.positions, before)


@pytest.mark.parametrize("slack", [np.nan, np.inf, -1e-3, "0.001", None, True])
def test_a_bad_contact_slack_is_named(slack):
    words = f"contact_slack_m: got {slack!r}, expected a finite number of metres >= 0"
    with pytest.raises(ValueError) as err:
        Crowd(**_crowd_kw(), contact_slack_m=slack)
    assert str(err.value) == words
    with pytest.raises(ValueError) as err:
        step(*_agents(), None, contact_slack_m=slack)
    assert str(err.value) == words


@pytest.mark.parametrize("slack", [0.0, 1e-3, np.float32(0.01), 1])
def test_a_contact_slack_of_any_real_type_is_taken(slack):
    Crowd(**_crowd_kw(), contact_slack_m=slack).step()
    assert np.isfinite(step(*_agents(), None, contact_slack_m=slack)[0]).all()
