"""The layout cache: entries equal fresh builds bit for bit, stale or corrupt ones are rebuilt,
writes are atomic, the in-process cache keeps a whole pool, and envs step alike from it."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from heronav.layouts import Attractors, Layout, cache, semantic_to_layout
from heronav.layouts.attractors import _GoalSampler
from heronav.layouts.registry import build_shipped_layout, load_layout, source_files
from heronav.layouts.routing import _Grid

NAMES = (
    "procthor/house_100",
    "procthor/houses_20/house_3",
    "procthor/klbr/house_8",
    "r2v/0513fae730eaf65b98f9580d024d",
    "r2v/09a30b61b563f93faf6a6466ffab",
    "r2v/6b5b5a009618990d68fa532a5f52",
)
"""Three layouts of each source."""


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    """Each test: an empty cache folder and an empty in-process cache."""
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "cache"))
    cache.clear_memory()
    yield
    cache.clear_memory()


def _same_array(a: np.ndarray, b: np.ndarray, where: str) -> None:
    assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), where
    assert a.dtype == b.dtype and a.shape == b.shape, where
    assert a.tobytes() == b.tobytes(), where
    assert a.flags.c_contiguous == b.flags.c_contiguous, where


def _same_value(a, b, where: str) -> None:
    if isinstance(a, np.ndarray):
        _same_array(a, b, where)
    elif isinstance(a, Attractors):
        for f in dataclasses.fields(a):
            _same_array(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, _Grid | _GoalSampler):
        assert type(a) is type(b) and vars(a).keys() == vars(b).keys(), where
        for k, v in vars(a).items():
            if k not in ("grid", "att", "_same"):  # references to entries compared on their own
                _same_value(v, vars(b)[k], f"{where}.{k}")
    else:
        assert type(a) is type(b) and a == b, where


def _same_layout(a: Layout, b: Layout) -> None:
    for f in dataclasses.fields(Layout):
        if f.name == "_cache":
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "obstacle_polygons":
            assert len(x) == len(y)
            for i, (p, q) in enumerate(zip(x, y, strict=True)):
                _same_array(p, q, f"polygon {i}")
                assert not q.flags.writeable
        elif isinstance(x, np.ndarray):
            _same_array(x, y, f.name)
            assert not y.flags.writeable, f.name
        else:
            assert type(x) is type(y) and x == y, f.name
    assert a._cache.keys() == b._cache.keys()
    for key, value in a._cache.items():
        _same_value(value, b._cache[key], str(key))


@pytest.mark.parametrize("name", NAMES)
def test_a_cached_layout_equals_a_fresh_build(name):
    built = load_layout(name)  # built and written
    assert cache.on_disk(name, source_files(name))
    fresh = cache.prepare(build_shipped_layout(name))
    _same_layout(fresh, built)
    cache.clear_memory()
    loaded = load_layout(name)  # read back from disk
    assert loaded is not built
    _same_layout(fresh, loaded)
    assert load_layout(name) is loaded  # then from memory


def test_entries_hold_the_derived_data_of_the_default_env_config():
    from heronav.sim import EnvConfig

    cfg = EnvConfig()
    assert {cfg.crowd.radius_m, cfg.robot.radius_m} <= set(cache.RESET_RADII_M)
    assert cfg.scenario.clearance_m in cache.RESET_CLEARANCES_M
    lay = load_layout(NAMES[0])
    for key in (("search_grid", 0.3), ("goal_sampler", 0.3), ("free_cells", 0.35)):
        assert key in lay._cache


def test_entries_live_under_the_cache_folder_of_the_environment(tmp_path):
    load_layout(NAMES[0])
    path = cache.entry_path(NAMES[0])
    assert path.is_file() and path.parent == tmp_path / "cache" / "layouts"
    assert [p for p in path.parent.iterdir() if p.name.endswith(".tmp")] == []


def _reload(name: str) -> Layout:
    cache.clear_memory()
    return load_layout(name)


def test_corrupt_or_truncated_entries_are_rebuilt(monkeypatch):
    name = NAMES[3]
    fresh = cache.prepare(build_shipped_layout(name))
    load_layout(name)
    path = cache.entry_path(name)
    good = path.read_bytes()
    builds = []
    monkeypatch.setattr(
        "heronav.layouts.registry.build_shipped_layout",
        lambda n: builds.append(n) or build_shipped_layout(n),
    )
    damaged = {
        "payload bit": good[:-100] + bytes([good[-100] ^ 1]) + good[-99:],
        "header bit": good[:40] + bytes([good[40] ^ 4]) + good[41:],
        "truncated": good[: len(good) // 2],
        "empty": b"",
        "garbage": os.urandom(len(good)),
    }
    for what, data in damaged.items():
        path.write_bytes(data)
        _same_layout(fresh, _reload(name))
        assert builds.pop() == name, what
        assert path.read_bytes() == good, what  # rewritten whole
    _same_layout(fresh, _reload(name))
    assert builds == []  # a valid entry is read, not rebuilt


def test_an_entry_is_stale_when_the_code_or_a_source_file_changes(monkeypatch, tmp_path):
    name = NAMES[0]
    load_layout(name)
    key = cache.layout_key(name, source_files(name))
    assert cache._read(cache.entry_path(name), key) is not None
    monkeypatch.setitem(cache._CODE_DIGESTS, cache.CODE_MODULES, "other code")
    assert cache.layout_key(name, source_files(name)) != key
    assert not cache.on_disk(name, source_files(name))
    monkeypatch.undo()
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "cache"))
    copy = tmp_path / "house.json"
    copy.write_bytes(source_files(name)[0].read_bytes())
    k0 = cache.layout_key(name, [copy])
    copy.write_bytes(copy.read_bytes() + b" ")
    os.utime(copy, ns=(1, 1))  # another size and time: read again
    assert cache.layout_key(name, [copy]) != k0


def test_an_unwritable_folder_leaves_the_cache_in_memory(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(cache.ENV_VAR, str(blocker))
    lay = load_layout(NAMES[0])
    assert load_layout(NAMES[0]) is lay
    assert not cache.on_disk(NAMES[0], source_files(NAMES[0]))


def _tiny(name: str) -> Layout:
    sem = np.zeros((30, 40), dtype=np.uint8)
    sem[10:14, 10 + hash(name) % 20 : 14 + hash(name) % 20] = 6  # a table
    return semantic_to_layout(sem, 0.05, name=name)


def test_the_memory_cache_keeps_more_layouts_than_a_pool_draws():
    names = [f"tiny/{i}" for i in range(100)]
    first = {n: cache.load(n, _tiny, ()) for n in names}
    assert all(cache.load(n, _tiny, ()) is first[n] for n in names)
    cache.clear_memory()
    again = cache.load(names[7], _tiny, ())
    assert again is not first[names[7]]
    _same_layout(first[names[7]], again)


def test_cached_orca_obstacles_equal_fresh_ones():
    from heronav.crowd import ObstacleSet
    from heronav.sim.world import layout_obstacles

    for name in (NAMES[1], NAMES[4]):
        lay = load_layout(name)
        fresh = ObstacleSet.from_polygons(lay.obstacle_polygons)
        fresh.cell_lists(5.5)
        for _ in range(2):  # built and stored, then read back
            got = layout_obstacles(lay, 5.5)
            assert vars(got).keys() == vars(fresh).keys()
            for k, v in vars(fresh).items():
                w = vars(got)[k]
                if k == "polygons":
                    assert all(np.array_equal(p, q) for p, q in zip(v, w, strict=True))
                elif k == "_cells":
                    assert v.keys() == w.keys()
                    for f in dataclasses.fields(v[5.5]):
                        a, b = getattr(v[5.5], f.name), getattr(w[5.5], f.name)
                        if isinstance(a, np.ndarray):
                            _same_array(a, b, f.name)
                        else:
                            assert type(a) is type(b) and a == b
                elif isinstance(v, np.ndarray):
                    _same_array(v, w, k)
                else:
                    assert type(v) is type(w) and v == w, k


def _rollout(env, steps: int = 120) -> list[np.ndarray]:
    obs, _ = env.reset(seed=5)
    rng = np.random.default_rng(0)
    out = [obs["robot"], env.unwrapped.state.ped_pos.copy()]
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(int(rng.integers(126)))
        out += [obs["robot"], obs["local_map"], np.array([r, term, trunc])]
        out.append(env.unwrapped.state.ped_pos.copy())
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs["robot"])
    return out


def test_a_single_env_steps_alike_over_a_pool_drawn_lazily_or_loaded_whole():
    """Cold cache: layouts load as they are drawn, each packed alone; warm: the whole pool at
    the first reset, one packed batch (the vector env's); the episodes are the same."""
    from heronav.envs import HeroNavEnv
    from heronav.sim import EnvConfig

    cfg = EnvConfig().replace(scenario={"split": "test", "max_layouts": 4, "n_humans": 5})
    cold = HeroNavEnv(cfg)
    cold.reset(seed=5)
    assert cold.sim._pool_batch is None  # one layout loaded, packed alone
    a = _rollout(cold)
    for li in range(4):
        cold.sim.layout(li)  # every entry on disk now
    cache.clear_memory()
    warm = HeroNavEnv(cfg)
    b = _rollout(warm)
    assert warm.sim._pool_batch is not None
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_a_single_env_loads_its_pool_at_once_only_from_current_entries(monkeypatch):
    from heronav.sim import EnvConfig, Simulator

    cfg = EnvConfig().replace(scenario={"split": "test", "max_layouts": 2, "n_humans": 3})
    sim = Simulator(cfg, 1)
    assert not sim._pool_on_disk()
    for li in range(2):
        sim.layout(li)
    assert sim._pool_batch is not None  # every layout loaded: one batch
    assert Simulator(cfg, 1)._pool_on_disk()
    monkeypatch.setitem(cache._CODE_DIGESTS, cache.CODE_MODULES, "edited layout code")
    assert not Simulator(cfg, 1)._pool_on_disk()  # stale entries: drawn one by one


def test_cli_build_cache_writes_the_entries_of_a_split(monkeypatch, capsys):
    from heronav.cli import main

    monkeypatch.setattr("heronav.layouts.registry.splits", lambda: {"val": NAMES[:2]})
    assert main(["layouts", "build-cache", "--split", "val"]) == 0
    out = capsys.readouterr().out
    assert "built 2, already cached 0" in out
    assert all(cache.on_disk(n, source_files(n)) for n in NAMES[:2])
    assert main(["layouts", "build-cache", "--split", "val"]) == 0
    assert "built 0, already cached 2" in capsys.readouterr().out


def test_the_distance_transform_gives_the_same_bits_on_every_call():
    """OpenCV's precise transform rounds by its output's address; ours fixes the address."""
    from heronav.geometry import clearance_cells
    from heronav.layouts.layout import distance_transform

    free = load_layout(NAMES[1]).free_mask
    ref = distance_transform(free)
    keep = [np.empty(k * 4 + 1, np.uint8) for k in range(1, 40)]  # move the allocator around
    for _ in range(20):
        keep.append(np.empty(int(np.random.default_rng(len(keep)).integers(1, 999)), np.uint8))
        _same_array(distance_transform(free), ref, "distance_transform")
    np.testing.assert_allclose(ref, clearance_cells(free), rtol=1e-6, atol=0)
