"""``benchmarks/env_throughput.py`` measures the crowds its rows name (issue #4)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from heronav.envs import HeroNavVectorEnv

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "env_throughput.py"


def _script():
    spec = importlib.util.spec_from_file_location("env_throughput", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("n", [5, 10])
def test_layout_rows_hold_the_crowd_they_name(n):
    """The crowd+env default caps ``house_100`` (20 m² of free floor) at 4 pedestrians; the
    benchmark's layout rows switch the cap off, so a row of ``n`` steps ``n`` pedestrians."""
    cfg = _script()._cfg("crowd+env", n, "procthor/house_100")
    venv = HeroNavVectorEnv(4, cfg)
    venv.reset(seed=0)
    assert venv.sim.layout_names == ("procthor/house_100",)
    assert venv.state.ped_active.sum(axis=1).tolist() == [n] * 4


def test_crowd_rows_hold_the_crowd_they_name():
    cfg = _script()._cfg("crowd", 10, "procthor/house_100")
    venv = HeroNavVectorEnv(2, cfg)
    venv.reset(seed=0)
    assert venv.state.ped_active.sum(axis=1).tolist() == [10, 10]
    assert (venv.state.layout == -1).all()
