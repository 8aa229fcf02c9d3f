"""Valid inputs that the fuzz cases spoil, shared by the case files and the hypothesis files."""

from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import heronav.envs  # noqa: F401 - registers the ids

REPO = Path(__file__).resolve().parents[2]
HERO_FILE = REPO / "src" / "heronav" / "policies" / "weights" / "hero-l-crowd.pt"
PREDICTOR_FILE = REPO / "src" / "heronav" / "predict" / "weights" / "sim.pt"


def _pt(x: float, z: float, y: float = 0.0) -> dict[str, float]:
    return {"x": x, "y": y, "z": z}


def _square(x0: int) -> list[dict[str, float]]:
    return [_pt(x0, 0), _pt(x0 + 3, 0), _pt(x0 + 3, 3), _pt(x0, 3)]


def _wall(a: tuple[int, int], b: tuple[int, int]) -> dict[str, Any]:
    return {
        "id": f"wall|1|{a[0]}|{a[1]}|{b[0]}|{b[1]}",
        "polygon": [_pt(*a), _pt(*b), _pt(*b, 2.5), _pt(*a, 2.5)],
    }


@pytest.fixture
def small_house() -> Callable[[], dict[str, Any]]:
    """A factory of fresh ProcTHOR house dicts: two 3 x 3 m rooms side by side, walls around
    the first, a door between them (loads in tens of milliseconds)."""

    def make() -> dict[str, Any]:
        corners = [(0, 0), (3, 0), (3, 3), (0, 3)]
        return {
            "rooms": [
                {"id": "room|1", "roomType": "Bedroom", "floorPolygon": _square(0)},
                {"id": "room|2", "roomType": "Kitchen", "floorPolygon": _square(3)},
            ],
            "walls": [_wall(a, b) for a, b in zip(corners, corners[1:] + corners[:1], strict=True)],
            "objects": [],
            "doors": [
                {
                    "room0": "room|1",
                    "room1": "room|2",
                    "wall0": "wall|1|3|0|3|3",
                    "wall1": "wall|2|3|0|3|3",
                    "holePolygon": [_pt(1, 0), _pt(2, 0, 2)],
                }
            ],
        }

    return make


R2V_WALL = "0\t0\t100\t0\twall\t1\t1\t"
"""A good R2V line (upstream writes a trailing tab)."""

R2V_PLAN = "\n".join(
    [
        R2V_WALL,
        "100\t0\t100\t100\twall\t1\t1\t",
        "100\t100\t0\t100\twall\t1\t1\t",
        "0\t100\t0\t0\twall\t1\t1\t",
        "50\t0\t50\t100\twall\t1\t1\t",
        "50\t40\t50\t80\tdoor\t1\t1\t",
        "10\t10\t40\t90\tbedroom\t1\t1\t",
        "60\t10\t90\t90\tkitchen\t1\t1\t",
    ]
)


@pytest.fixture
def r2v_plan() -> str:
    """An R2V plan of two rooms and a door between them; its first line is a wall."""
    return R2V_PLAN


@pytest.fixture
def eth_text() -> str:
    """Three good ``frame ped x y`` lines."""
    return "10\t1\t1.5\t-2.25\n10\t2\t3.0\t4.0\n20\t1\t1.75\t-2.0\n"


@pytest.fixture(scope="session")
def hero_file() -> Path:
    """A shipped HERO checkpoint, to cut and flip."""
    return HERO_FILE


@pytest.fixture(scope="session")
def predictor_file() -> Path:
    """The shipped predictor weights."""
    return PREDICTOR_FILE


@pytest.fixture(scope="session")
def hero_checkpoint_bytes() -> bytes:
    return HERO_FILE.read_bytes()


@pytest.fixture(scope="module")
def continuous_env():
    env = gym.make("HeroNav-Crowd-Continuous-v0")
    yield env
    env.close()


@pytest.fixture
def refused_action() -> Callable[..., str]:
    """``check(env, action, words, options=None)``: after a seeded reset, stepping ``action``
    raises a ValueError naming it before the state moves, and a good step still works;
    returns the message."""

    def check(env, action, words: str, options=None) -> str:
        env.reset(seed=3, options=options)
        state = env.unwrapped.state.copy()
        with pytest.raises(ValueError) as err:
            env.step(action)
        msg = str(err.value)
        assert type(err.value) is ValueError and msg.startswith("action: "), msg
        assert words in msg and "\n" not in msg, (words, msg)
        after = env.unwrapped.state
        assert after.t[0] == state.t[0]
        np.testing.assert_array_equal(after.robot_pos, state.robot_pos)
        np.testing.assert_array_equal(after.ped_pos, state.ped_pos)
        obs, reward, *_ = env.step(env.action_space.sample())
        assert np.isfinite(reward) and all(np.isfinite(v).all() for v in obs.values())
        return msg

    return check
