"""Malformed arrays to the crowd API (``heronav.crowd.orca_velocities`` and ``Crowd``): NaN,
wrong shapes, non-positive radii and mismatched lengths each give a ``ValueError`` naming the
argument."""

import numpy as np
import pytest

from heronav.crowd import Crowd, orca_velocities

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
    with pytest.raises(ValueError, match=rf"n_steps must be >= 1, got {n_steps}"):
        Crowd(**_crowd_kw()).step(n_steps)


def test_a_live_array_made_non_finite_is_caught_by_step_checked():
    crowd = Crowd(**_crowd_kw())
    crowd.positions[2, 1] = np.nan
    with pytest.raises(ValueError, match="positions, velocities and goals must stay finite"):
        crowd.step_checked()


KNOWN_BUG = (
    "bug left (heronav/crowd/orca.py and crowd.py, not files listed for fixes): numpy's own "
    "conversion or broadcast error, which does not name the argument"
)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=KNOWN_BUG)
@pytest.mark.parametrize(
    ("arg", "value"),
    [
        ("positions", np.full((N, 2), "x")),
        ("radii", np.full(N, "0.3x")),
        ("max_speeds", [[1.0], [1.0, 2.0]]),  # ragged
    ],
)
def test_a_non_numeric_argument_is_named(arg, value):
    args = _agents()
    args[ARGS.index(arg)] = value
    with pytest.raises(ValueError) as err:
        orca_velocities(*args, None)
    assert str(err.value).startswith(f"{arg}: "), str(err.value)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=KNOWN_BUG)
@pytest.mark.parametrize("name", ["radii", "max_speeds", "pref_speeds"])
def test_a_crowd_per_agent_array_of_the_wrong_length_is_named(name):
    kw = _crowd_kw()
    kw[name] = np.full(N - 1, 0.3)
    with pytest.raises(ValueError) as err:
        Crowd(**kw)
    assert str(err.value).startswith(f"{name}: "), str(err.value)
