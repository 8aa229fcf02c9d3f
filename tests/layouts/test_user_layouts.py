"""The user's own layouts (``file:`` names, ``heronav eval --layouts DIR``): built by the shipped
layouts' loaders and rules, cached by content, drawn ``k mod L`` by eval, and clear errors for a
bad folder or file."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest
import yaml

from heronav.cli import main
from heronav.layouts import cache, load_layout, user_layout_names
from heronav.layouts.assets import PROCTHOR_DIR, R2V_DIR
from heronav.layouts.furnish import stable_seed
from heronav.layouts.r2v_parse import r2v_index
from heronav.layouts.registry import source_files, user_layout_name

R2V_NAME = "r2v/0513fae730eaf65b98f9580d024d"
HOUSE_NAME = "procthor/houses_20/house_3"
HOUSES = PROCTHOR_DIR / "houses" / "zhiyuan-gao_procthor"


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    """Each test: its own layout cache, never the user's."""
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "cache"))


def _room() -> np.ndarray:
    """A 6 m x 4 m walled room (our ids at 5 cm) with a bed."""
    a = np.full((80, 120), 1, dtype=np.uint8)
    a[2:-2, 2:-2] = 0
    a[30:50, 50:80] = 3
    return a


@pytest.fixture
def folder(tmp_path):
    d = tmp_path / "homes"
    d.mkdir()
    shutil.copy(R2V_DIR / r2v_index()[R2V_NAME]["file"], d / "plan.txt")
    shutil.copy(HOUSES / "houses_20" / "house_3.json", d / "house.json")
    np.save(d / "room.npy", _room())
    (d / "room.yaml").write_text("resolution_m: 0.05\n")
    return d


def test_eval_draws_the_folders_layouts_k_mod_l(folder, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["eval", "--policy", "orca", "--layouts", str(folder), "--episodes", "4",
                 "--humans", "2", "--envs", "2", "--out", str(out), "--json"]) == 0  # fmt: skip
    assert json.loads(capsys.readouterr().out.splitlines()[-1])["episodes"] == 4
    names = [user_layout_name(folder / f) for f in ("house.json", "plan.txt", "room.npy")]
    with open(out / "episodes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["layout"] for r in rows] == [names[k % 3] for k in range(4)]
    scenario = yaml.safe_load((out / "config.yaml").read_text())["scenario"]
    assert scenario["kind"] == "crowd+env" and scenario["split"] == ""
    assert scenario["layouts"] == names


def test_a_copy_of_the_folder_elsewhere_gives_the_same_episodes(folder, tmp_path, capsys):
    copy = tmp_path / "elsewhere" / "homes"
    shutil.copytree(folder, copy)
    rows = []
    for d in (folder, copy):
        out = tmp_path / f"out-{len(rows)}"
        assert main(["eval", "--policy", "orca", "--layouts", str(d), "--episodes", "3",
                     "--humans", "3", "--envs", "3", "--out", str(out), "--json"]) == 0  # fmt: skip
        with open(out / "episodes.csv", newline="") as fh:
            rows.append([{k: v for k, v in r.items() if k != "layout"} for r in csv.DictReader(fh)])
    capsys.readouterr()
    assert rows[0] == rows[1]


def test_a_user_file_gives_the_shipped_layout_of_its_source(tmp_path):
    d = tmp_path / "homes"
    d.mkdir()
    # ProcTHOR: no options, the same house.
    shutil.copy(HOUSES / "houses_20" / "house_3.json", d / "house.json")
    # R2V: with the shipped scale and furnishing seed, the same furnished plan.
    row = r2v_index()[R2V_NAME]
    shutil.copy(R2V_DIR / row["file"], d / "plan.txt")
    (d / "plan.yaml").write_text(
        f"px_per_m: {row['est_px_per_m']}\nfurnish_seed: {stable_seed(R2V_NAME)}\n"
    )
    # A list of houses: one layout per house.
    shutil.copy(PROCTHOR_DIR / "houses" / "michael-quinlan_procthor" / "hallway_houses.json",
                d / "hallway.json")  # fmt: skip
    # A semantic map of a shipped layout's own grid.
    ref = load_layout(HOUSE_NAME)
    np.save(d / "grid.npy", ref.semantic)
    (d / "grid.yaml").write_text(f"resolution_m: 0.05\norigin_m: {ref.origin_m.tolist()}\n")

    names = user_layout_names(d)
    hallway = [user_layout_name(d / "hallway.json", i) for i in range(10)]
    assert names == (
        user_layout_name(d / "grid.npy"),
        *hallway,
        user_layout_name(d / "house.json"),
        user_layout_name(d / "plan.txt"),
    )
    for name, shipped in (
        (names[-2], HOUSE_NAME),
        (names[-1], R2V_NAME),
        (hallway[3], "procthor/hallway/house_3"),
        (names[0], HOUSE_NAME),
    ):
        lay, ref = load_layout(name), load_layout(shipped)
        assert lay.name == name
        assert lay.semantic.dtype == ref.semantic.dtype
        np.testing.assert_array_equal(lay.semantic, ref.semantic, err_msg=name)
        np.testing.assert_array_equal(lay.origin_m, ref.origin_m, err_msg=name)
        assert len(lay.obstacle_polygons) == len(ref.obstacle_polygons), name
    furniture = load_layout(R2V_NAME).metadata["furniture"]
    assert load_layout(names[-1]).metadata["furniture"] == furniture


def test_an_r2v_file_is_furnished_by_its_stem_and_cached_by_content(folder):
    name = user_layout_name(folder / "plan.txt")
    lay = load_layout(name)
    assert lay.source == "r2v" and lay.metadata["furnish_seed"] == stable_seed("plan")
    files = source_files(name)
    assert files[0] == folder / "plan.txt" and cache.on_disk(name, files)
    assert source_files(user_layout_name(folder / "room.npy"))[:2] == [
        folder / "room.npy",
        folder / "room.yaml",
    ]
    before = cache.layout_key(name, files)
    (folder / "plan.yaml").write_text("furnish_seed: 7\n")
    assert cache.layout_key(name, source_files(name)) != before


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        (lambda d: shutil.rmtree(d), "not a folder"),
        (lambda d: [p.unlink() for p in d.iterdir()], "no layout file"),
        (lambda d: (d / "notes.md").write_text("x"), "notes.md: not a layout file"),
        (lambda d: (d / "room.yaml").unlink(), "needs its cell size"),
        (lambda d: (d / "room.yaml").write_text("resolution: 0.05\n"), "unknown key(s)"),
        (lambda d: (d / "room.yaml").write_text("resolution_m: -1\n"), "resolution_m"),
        (
            lambda d: (d / "room.yaml").write_text("resolution_m: 0.05\ncategories: [x]\n"),
            "unknown category name 'x'",
        ),
        (lambda d: (d / "other.yaml").write_text("{}\n"), "a sidecar without a layout file"),
        (lambda d: shutil.copy(d / "plan.txt", d / "room.txt"), "shares its stem"),
        (lambda d: (d / "bad.txt").write_text("1\t2\n"), "bad.txt: line 1"),
        (lambda d: (d / "bad.json").write_text("{"), "bad.json: line 1"),
    ],
)
def test_a_bad_folder_or_file_is_named(folder, setup, message, capsys):
    setup(folder)
    assert main(["eval", "--policy", "orca", "--layouts", str(folder), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --layouts: ") and message in err


@pytest.mark.parametrize(
    ("extra", "message"),
    [(["--scenario", "crowd"], "drop --scenario crowd"), (["--split", "val"], "drop --split")],
)
def test_layouts_are_a_crowd_env_setting(folder, extra, message, capsys):
    args = ["eval", "--policy", "orca", "--layouts", str(folder), "--episodes", "1", *extra]
    assert main(args) == 2
    assert message in capsys.readouterr().err
