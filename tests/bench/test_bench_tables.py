"""Protocol v2 tables: the runners agree, cells are cached and resumed, McNemar is exact, and
what is not available is listed, never filled in."""

from __future__ import annotations

import json
import math

import pytest

from heronav.bench import cells, tables
from heronav.bench.methods import methods
from heronav.bench.protocol import DENSITIES, Cell, cell_config, protocol_hash, table_cells
from heronav.bench.runners import MethodSpec, chunks, run_episodes
from heronav.cli import main
from heronav.policies.hero_checkpoint import shipped_checkpoint


@pytest.fixture
def bench_cache(tmp_path, monkeypatch):
    """A fresh results cache (the layout cache stays where it is)."""
    d = tmp_path / "bench-cache"
    monkeypatch.setattr(cells, "cells_dir", lambda: d)
    return d


def test_mcnemar_p_is_the_exact_binomial_tail():
    # 5 discordant pairs, all one way: 2 * (1/2)^5
    a = [True] * 5 + [False] * 3
    b = [False] * 5 + [False] * 3
    assert tables.mcnemar_p(a, b) == pytest.approx(2 / 32)
    # 1 against 4: 2 * (C(5,0) + C(5,1)) / 32
    a = [True, False, False, False, False, True]
    b = [False, True, True, True, True, True]
    assert tables.mcnemar_p(a, b) == pytest.approx(2 * 6 / 32)
    assert tables.mcnemar_p([True, False], [True, False]) == 1.0
    with pytest.raises(ValueError, match="not paired"):
        tables.mcnemar_p([True], [True, False])


def test_protocol_cells_and_configs():
    assert [c.density for c in table_cells(1)] == list(DENSITIES)
    cfg = cell_config(Cell("crowd+env", 0.05))
    assert cfg.scenario.split == "test" and cfg.scenario.humans_per_m2 == 0.05
    assert cfg.scenario.n_humans == 10
    assert cell_config(Cell("crowd")).scenario.kind == "crowd"
    assert cell_config(Cell("dataset")).scenario.kind == "dataset"
    with pytest.raises(ValueError, match="setting 'sdd' is not one of"):
        cell_config(Cell("sdd"))
    assert len(protocol_hash()) == 16


def test_method_specs_and_chunks_reject_bad_input():
    with pytest.raises(ValueError, match="kind: 'sarl' is not one of"):
        MethodSpec("sarl")
    for kind in ("hero", "rgl", "sg-d3qn", "ir-re3"):
        with pytest.raises(ValueError, match=r"checkpoint: required for the kinds \['hero'"):
            MethodSpec(kind)
    with pytest.raises(ValueError, match="and only for them"):
        MethodSpec("orca", checkpoint="x.pt")
    with pytest.raises(ValueError, match="backend: 'mpi'"):
        run_episodes(MethodSpec("orca"), cell_config(Cell("crowd")), "test", 0, 2, backend="mpi")
    got = chunks(MethodSpec("orca"), cell_config(Cell("crowd")), "test", 5, 7, chunk=3)
    assert [(c.start, c.n) for c in got] == [(5, 3), (8, 3), (11, 1)]


def test_the_shipped_models_are_labelled_by_what_they_know():
    env = {m.label: m for m in methods("crowd+env", table=1)}
    assert env["ORCA*-k"].runs[0].spec == MethodSpec("orca")
    hero_k = env["HERO-k (local map)"]
    have = [r for r in hero_k.runs if r.spec is not None]
    assert [r.seed for r in have] == [2]
    assert have[0].spec.checkpoint == str(shipped_checkpoint("crowd+env", "l"))
    assert all(r.spec is None and r.missing for r in env["HERO-l"].runs)
    assert all(r.spec is None for r in env["RGL-g"].runs)
    cmd = env["SG-D3QN-l"].runs[1].missing
    assert cmd == "heronav train --config configs/sg-d3qn-l-env.yaml --seed 1"
    assert {"RGL-l", "RGL-g", "SG-D3QN-g", "IR-RE3-l", "IR-RE3-g"} <= set(env)
    crowd = {m.label: m for m in methods("crowd", table=2)}
    assert set(crowd) == {"ORCA*-k", "RGL", "HERO-l", "HERO+-l", "ceiling (clairvoyant)"}
    rgl = crowd["RGL"].runs  # seed 0 shipped (weights/shipped.json), the others not trained
    assert rgl[0].chosen and rgl[0].spec.checkpoint.endswith("rgl-crowd.pt")
    assert rgl[1].missing == "heronav train --config configs/rgl-crowd.yaml --seed 1"
    assert crowd["ceiling (clairvoyant)"].runs[0].spec == MethodSpec("clairvoyant")


@pytest.mark.parametrize("backend", ["process", "ray"])
def test_runners_give_the_rows_of_the_serial_run(backend):
    if backend == "ray":
        pytest.importorskip("ray")
    cfg = cell_config(Cell("crowd+env", 0.1))
    spec = MethodSpec("hero", checkpoint=str(shipped_checkpoint("crowd+env", "l")))
    serial = run_episodes(spec, cfg, "test", 3, 5, chunk=2, n_env=2)
    other = run_episodes(spec, cfg, "test", 3, 5, chunk=2, n_env=2, backend=backend, workers=2)
    assert [r["episode"] for r in serial] == [3, 4, 5, 6, 7]
    assert other == serial


def test_tables_are_cached_resumed_and_list_what_is_missing(bench_cache, tmp_path, capsys):
    argv = ["bench", "tables", "--table", "1", "--episodes", "3", "--chunk", "2",
            "--methods", "ORCA*", "ceiling", "--out"]  # fmt: skip
    assert main([*argv, str(tmp_path / "a")]) == 0
    first = capsys.readouterr().out
    assert "runs: 6 computed, 0 from the cache" in first
    # one chunk lost (a run killed before it finished): only that one is computed again
    entries = sorted(bench_cache.glob("*.json"))
    assert len(entries) == 12  # 6 runs of 2 chunks (2 + 1 episodes)
    lost = json.loads(entries[0].read_text())["meta"]
    entries[0].unlink()
    assert main([*argv, str(tmp_path / "b")]) == 0
    again = capsys.readouterr().out
    assert "runs: 1 computed, 5 from the cache" in again
    n_lost = lost["episodes"][1]
    assert f"{lost['run']}: computed {n_lost} episodes" in again
    assert f"(the other {3 - n_lost} from the cache)" in again
    assert main([*argv, str(tmp_path / "c")]) == 0
    assert "runs: 0 computed, 6 from the cache" in capsys.readouterr().out
    a, c = ((tmp_path / d / "cells.csv").read_bytes() for d in "ac")
    assert a == c
    md = (tmp_path / "a" / "tables.md").read_text()
    assert "### crowd+env@0.05" in md and "ceiling (clairvoyant)" in md
    meta = json.loads((tmp_path / "a" / "tables.json").read_text())
    assert meta["protocol"] == protocol_hash() and meta["episodes"] == [0, 3]
    runs = {(r["cell"], r["method"]): r for r in meta["runs"]}
    ceil = runs[("crowd+env@0.05", "ceiling (clairvoyant)")]
    orca = runs[("crowd+env@0.05", "ORCA*-k")]
    if ceil["summary"]["sr"]:
        assert math.isclose(orca["sr_over_ceiling"], orca["summary"]["sr"] / ceil["summary"]["sr"])
    assert (tmp_path / "a" / "table1.png").stat().st_size > 0


def test_the_dataset_table_runs_the_crowd_models_on_the_recordings(bench_cache, tmp_path):
    assert main(["bench", "tables", "--table", "3", "--episodes", "6", "--methods", "ORCA*",
                 "HERO", "--out", str(tmp_path)]) == 0  # fmt: skip
    md = (tmp_path / "tables.md").read_text()
    scenes = md[md.index("Per scene") :].splitlines()
    assert scenes[2] == "| method | seed | eth | hotel | univ | zara1 | zara2 |"
    orca = next(line for line in scenes if line.startswith("| ORCA*-k |")).split(" | ")
    assert all(" / " in c for c in orca[2:])  # 6 episodes: scenes 0..4, eth twice
    rows = (tmp_path / "cells.csv").read_text().splitlines()[1:]
    ok = [r.split(",")[3:7] for r in rows if ",ok," in r]  # method, seed, chosen, status
    assert ok == [["ORCA*-k", "", "", "ok"], ["HERO-l", "1", "1", "ok"]]
    meta = json.loads((tmp_path / "tables.json").read_text())
    hero = next(r for r in meta["runs"] if r["method"] == "HERO-l" and r["kind"])
    assert hero["checkpoint"] == "heronav/policies/weights/hero-l-crowd.pt"
    assert hero["options"] == {}
