"""``benchmarks/soak.py``: the soak's counts stay zero over short runs (the full run of 10^6
steps is ``python benchmarks/soak.py``)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "soak.py"


def _soak():
    if "heronav_soak" in sys.modules:
        return sys.modules["heronav_soak"]
    spec = importlib.util.spec_from_file_location("heronav_soak", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["heronav_soak"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def _assert_clean(report) -> None:
    """Every count zero, at spawn and inside episodes."""
    assert report.n_exceptions == 0, report.first_tracebacks
    for k in ("nonfinite_obs", "nonfinite_reward", "obs_out_of_space", "ped_overlaps"):
        assert report.total(k) == 0, (k, report.counts, report.incidents)
    assert report.total("centres_in_obstacles") == 0, report.incidents
    assert report.counts["episode"]["obstacle_entries"] == 0, report.incidents
    assert report.counts["reset"]["obstacle_entries"] == 0, report.incidents


def test_soak_short_run_random_actions():
    """A few thousand random-action steps in open space and in the training layouts."""
    soak = _soak()
    cells = (soak.CELLS[1], soak.CELLS[5])  # crowd-10, env-0.2/m2
    report = soak.run_soak(3_000, hero_share=0.0, n_env=8, seed=1, chunk=25, cells=cells)
    assert report.steps >= 3_000
    assert {label for label, _ in report.steps_by} <= {c.label for c in cells}
    _assert_clean(report)
    assert report.rss and all(m > 0 for _, m in report.rss)
    text = soak.format_report(report)
    assert "OK: every count is zero" in text


def test_soak_counts_a_planted_overlap():
    """The checks see what they count: two pedestrians planted on each other and one on a
    wall are found."""
    soak = _soak()
    slot = soak._Slot(soak.CELLS[5], "random", 2, seed=0)
    obs, _ = slot.venv.reset(seed=0)
    report = soak.SoakReport()
    soak._check(report, slot, obs, None)
    assert report.failures == {}
    st = slot.venv.state
    st.ped_active[0, :2] = True
    st.ped_pos[0, 1] = st.ped_pos[0, 0] + [0.1, 0.0]
    seg = slot.venv.sim.layout(int(st.layout[1])).obstacle_segments()[0]
    st.ped_active[1, 0] = True
    st.ped_pos[1, 0] = seg.mean(axis=0)
    st.t[:] = 3
    soak._check(report, slot, obs, None)
    assert report.counts["episode"]["ped_overlaps"] >= 1
    assert report.counts["episode"]["obstacle_entries"] >= 1
    assert report.max_overlap_m == pytest.approx(0.5)


@pytest.mark.slow
def test_soak_20k_steps_all_cells_with_hero():
    soak = _soak()
    report = soak.run_soak(20_000, hero_share=0.05, seed=0)
    assert report.steps >= 20_000
    assert sum(n for (_, pol), n in report.steps_by.items() if pol == "hero") > 0
    _assert_clean(report)


def test_memory_reading_splits_rss():
    """``memory_mib`` reads the total and its anonymous and file-backed parts, which add up to
    at most the total (the rest is shared memory)."""
    soak = _soak()
    total, anon, file = soak.memory_mib()
    assert total > 0 and anon > 0 and file > 0
    assert anon + file <= total + 1e-6


def test_soak_warm_layouts_ends_warm_up_before_counting():
    """With the warm-up pass, every slot has stepped in every layout of its pool before the
    first reading, so the whole counted run is after warm-up; without it, a short run's readings
    say that warm-up is not over."""
    soak = _soak()
    cells = (soak.CELLS[1], soak.CELLS[5])  # crowd-10 (open space), env-0.2/m2 (the train split)
    report = soak.run_soak(
        1_000, hero_share=0.0, n_env=8, seed=2, chunk=25, cells=cells, warm_layouts=True
    )
    _assert_clean(report)
    n_train = report.n_layouts
    assert n_train > 1
    assert report.n_pairs == 1 + n_train
    assert report.warm_steps > 0 and report.memory_built is not None
    first = report.memory[0]
    assert first.steps == 0 and first.pairs == report.n_pairs and first.layouts == n_train
    assert report.warm_reading() is first
    assert report.steps_by.total() == report.steps  # the pass's steps are not counted
    text = soak.format_report(report)
    assert "growth after warm-up: RSS" in text and "at 0 steps" in text

    cold = soak.run_soak(800, hero_share=0.0, n_env=8, seed=2, chunk=25, cells=cells)
    assert cold.memory[0].pairs == 0 and cold.memory[-1].pairs < cold.n_pairs
    assert cold.warm_reading() is None
    assert "not over by the last reading" in soak.format_report(cold)
