import argparse

import numpy as np
import pytest

from heronav.geometry import point_segment_distance, points_in_polygon
from heronav.layouts import (
    NUM_CATEGORIES,
    WALL,
    CumulativeMap,
    attractors,
    geodesic_distance_field,
    geodesic_path,
    local_map,
    path_length,
    sample_free_points,
    sample_pedestrian_goal,
    sample_start_goal,
)
from heronav.layouts.routing import components, traversable


@pytest.mark.parametrize("which", ["house", "plan"])
def test_free_samples_are_outside_obstacles_with_clearance(which, request):
    lay = request.getfixturevalue(which)
    pts = sample_free_points(lay, np.random.default_rng(0), 300, clearance_m=0.3)
    d = point_segment_distance(pts, lay.obstacle_segments()).min(axis=1)
    # Polygons are simplified within 0.75 cell of the cell boundaries.
    assert (d >= 0.3 - 0.75 * lay.resolution_m).all()
    for poly, cat in zip(lay.obstacle_polygons, lay.obstacle_categories, strict=True):
        if cat != WALL:
            assert not points_in_polygon(pts, poly).any()


@pytest.mark.parametrize("which", ["house", "plan"])
def test_start_goal_pairs_are_connected_and_in_range(which, request):
    lay = request.getfixturevalue(which)
    rng = np.random.default_rng(1)
    lab = components(lay)
    for _ in range(10):
        s, g, d = sample_start_goal(lay, rng, 0.35, 2.0, 8.0)
        rs, rg = (np.floor((p - lay.origin_m) / lay.resolution_m).astype(int)[::-1] for p in (s, g))
        assert lab[rs[0], rs[1]] == lab[rg[0], rg[1]] > 0
        assert lay.clearance_m()[rs[0], rs[1]] >= 0.35 and lay.clearance_m()[rg[0], rg[1]] >= 0.35
        assert 2.0 <= d <= 8.0
        path = geodesic_path(lay, s, g)
        # The smoothed path is no longer than the grid geodesic and no shorter than the chord.
        assert np.linalg.norm(g - s) - 1e-9 <= path_length(path) <= d + 1e-6
        # Every point along every path segment keeps the body radius from obstacle cells.
        free = traversable(lay)
        for a, b in zip(path[:-1], path[1:], strict=True):
            t = np.linspace(0, 1, int(np.linalg.norm(b - a) / (0.1 * lay.resolution_m)) + 2)[
                :, None
            ]
            rc = np.floor((a + t * (b - a) - lay.origin_m) / lay.resolution_m).astype(int)[:, ::-1]
            assert free[rc[:, 0], rc[:, 1]].all()


def test_sampling_is_deterministic_for_a_generator_state(house):
    a = sample_start_goal(house, np.random.default_rng(5), 0.3, 1.0, 10.0)
    b = sample_start_goal(house, np.random.default_rng(5), 0.3, 1.0, 10.0)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2]


def test_geodesic_distance_field_on_known_layout(house):
    # Straight line inside one room: geodesic equals Euclidean to within the 8-grid's error.
    s = np.array([1.5, 1.5])
    dist = geodesic_distance_field(house, s)
    r, c = np.floor((np.array([2.5, 1.5]) - house.origin_m) / 0.05).astype(int)[::-1]
    assert dist[r, c] == pytest.approx(1.0, abs=0.06)
    assert np.isinf(dist[0, 0])


def test_attractors_beside_objects_with_dwell(house):
    att = attractors(house)
    assert len(att) >= 10
    assert set(np.unique(att.categories)) <= {4, 6, 7, 8}
    cl = house.clearance_m()
    rc = np.floor((att.positions - house.origin_m) / 0.05).astype(int)[:, ::-1]
    assert (cl[rc[:, 0], rc[:, 1]] >= 0.3).all()
    d = np.linalg.norm(att.positions[:, None] - att.positions[None], axis=-1)
    assert d[np.triu_indices(len(att), 1)].min() >= 0.7 - 1e-9
    dwell = att.sample_dwell(np.random.default_rng(0), np.arange(len(att)))
    assert ((dwell >= att.dwell_range_s[:, 0]) & (dwell < att.dwell_range_s[:, 1])).all()
    goal, t = sample_pedestrian_goal(house, np.random.default_rng(3), np.array([1.5, 1.5]), 1.0)
    assert t > 0 and np.min(np.linalg.norm(att.positions - goal, axis=1)) == 0


def test_local_map_equals_hand_computed_crop(house):
    pose = np.array([4.013, 6.021])
    m = local_map(house, pose)
    assert m.shape == (NUM_CATEGORIES, 64, 64) and m.dtype == np.uint8
    # Hand computation: 128 x 128 cells at 5 cm whose centres lie in the 6.4 m window, one-hot,
    # max over 2 x 2 blocks.
    c0, r0 = np.floor((pose - house.origin_m) / 0.05 - 64 + 0.5).astype(int)
    crop = house.semantic[r0 : r0 + 128, c0 : c0 + 128]
    assert crop.shape == (128, 128)
    onehot = crop[None] == np.arange(NUM_CATEGORIES)[:, None, None]
    expected = onehot.reshape(NUM_CATEGORIES, 64, 2, 64, 2).max(axis=(2, 4))
    assert np.array_equal(m, expected.astype(np.uint8))
    # Heading 0 is world-aligned; heading pi/2 turns the map a quarter turn.
    assert np.array_equal(local_map(house, pose, 0.0), m)
    q = local_map(house, pose, np.pi / 2)
    assert np.array_equal(q, np.transpose(m, (0, 2, 1))[:, ::-1, :])


def test_local_map_outside_is_wall(house):
    m = local_map(house, np.array([-50.0, -50.0]))
    assert m[WALL].all() and m.sum() == 64 * 64


def test_cumulative_map_accumulates(house):
    cm = CumulativeMap(house)
    v0 = cm.view(np.array([2.0, 2.0]))
    assert v0.shape == (NUM_CATEGORIES + 2, 64, 64) and v0.sum() == 0
    cm.observe(np.array([2.0, 2.0]))
    v1 = cm.view(np.array([2.0, 2.0]))
    explored = v1[NUM_CATEGORIES].sum()
    assert explored == 16 * 16 or explored == 17 * 17 or 16 * 16 <= explored <= 17 * 17
    assert v1[NUM_CATEGORIES + 1].sum() == 1
    cm.observe(np.array([2.0, 8.0]))
    v2 = cm.view(np.array([2.0, 2.0]))
    assert v2[NUM_CATEGORIES].sum() > explored and v2[NUM_CATEGORIES + 1].sum() == 2
    # Unobserved cells carry no category; observed ones exactly one or more.
    seen = v2[NUM_CATEGORIES].astype(bool)
    assert (v2[:NUM_CATEGORIES].sum(axis=0)[~seen] == 0).all()
    assert (v2[:NUM_CATEGORIES].sum(axis=0)[seen] >= 1).all()
    cm.reset()
    assert cm.view(np.array([2.0, 2.0])).sum() == 0


def _cli(argv):
    from heronav.layouts.cli import register

    parser = argparse.ArgumentParser(prog="heronav")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_show_writes_png(tmp_path, capsys):
    out = tmp_path / "h.png"
    assert (
        _cli(["layouts", "show", "procthor/houses_20/house_3", "--paths", "2", "--out", str(out)])
        == 0
    )
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_show_semantic_and_bad_file(tmp_path, house, capsys):
    npy = tmp_path / "m.npy"
    np.save(npy, np.asarray(house.semantic))
    assert (
        _cli(
            [
                "layouts",
                "show",
                "--semantic",
                str(npy),
                "--paths",
                "1",
                "--out",
                str(tmp_path / "m.png"),
            ]
        )
        == 0
    )
    bad = tmp_path / "bad.txt"
    bad.write_text("1\t2\twall\n")
    assert _cli(["layouts", "show", "--r2v", str(bad), "--out", str(tmp_path / "b.png")]) == 2
    assert "bad.txt: line 1" in capsys.readouterr().err


def test_cli_list_through_main(monkeypatch, capsys):
    import heronav.cli
    import heronav.layouts.cli as lcli

    monkeypatch.setattr(heronav.cli, "SUBCOMMANDS", ("heronav.layouts.cli",))
    monkeypatch.setattr(
        "heronav.layouts.registry.layout_names", lambda source=None: ["procthor/house_100"]
    )
    assert lcli is not None
    assert heronav.cli.main(["layouts", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1].split()[:2] == ["procthor/house_100", "procthor"]


def _pedestrian_goal_numpy(layout, rng, from_xy, attractor_prob, radius_m=0.3):
    """``sample_pedestrian_goal`` as written before its cached tables (issue #4)."""
    from heronav.layouts.routing import snap_to_free

    lab = components(layout, radius_m)
    s = snap_to_free(layout, from_xy, radius_m)
    comp = lab[s[0], s[1]]
    att = attractors(layout, radius_m)
    if len(att) and rng.random() < attractor_prob:
        rc = np.floor((att.positions - layout.origin_m) / layout.resolution_m).astype(int)[:, ::-1]
        same = np.flatnonzero(lab[rc[:, 0], rc[:, 1]] == comp)
        if same.size:
            k = int(same[int(rng.integers(same.size))])
            return att.positions[k].copy(), float(att.sample_dwell(rng, k))
    for _ in range(100):
        p = sample_free_points(layout, rng, 1, radius_m)[0]
        r, c = np.floor((p - layout.origin_m) / layout.resolution_m).astype(int)[::-1]
        if lab[r, c] == comp:
            return p, 0.0
    return np.asarray(from_xy, dtype=np.float64).copy(), 0.0


@pytest.mark.parametrize("which", ["house", "plan"])
def test_pedestrian_goals_draw_as_the_numpy_formulation(which, request):
    lay = request.getfixturevalue(which)
    starts = sample_free_points(lay, np.random.default_rng(11), 60, 0.3)
    for k, p in enumerate(starts):
        for prob in (0.0, 0.5, 1.0):
            a, b = np.random.default_rng(k), np.random.default_rng(k)
            goal, dwell = sample_pedestrian_goal(lay, a, p, prob)
            ref_goal, ref_dwell = _pedestrian_goal_numpy(lay, b, p, prob)
            np.testing.assert_array_equal(goal, ref_goal)
            assert dwell == ref_dwell and a.random() == b.random()
