"""The compiled grid search gives exactly what scikit-image's ``MCP_Geometric`` gives.

``heronav.layouts.routing`` runs a compiled replica of ``MCP_Geometric`` on a reused workspace;
routes feed every pedestrian, so any difference would change episodes. Each layout is queried
with random free start/goal pairs and with arbitrary points (snapping, unreachable goals) and
compared with the reference search (``heronav.layouts.routing_reference``).
"""

from __future__ import annotations

import numpy as np
import pytest

from heronav.layouts import (
    UnreachableError,
    geodesic_distance_field,
    geodesic_path,
    load_layout,
    routing,
    sample_free_points,
)
from heronav.layouts import _search as search
from heronav.layouts import routing_reference as reference

LAYOUTS = [
    "procthor/houses_20/house_3",
    "procthor/house_100",
    "procthor/hallway/house_0",
    "procthor/klbr/house_8",
    "r2v/0513fae730eaf65b98f9580d024d",
]


def _path_or_error(lay, s, g, radius_m):
    try:
        return geodesic_path(lay, s, g, radius_m)
    except UnreachableError as e:
        return str(e)


def _pairs(lay, rng, n_free, n_any, radius_m):
    free = sample_free_points(lay, rng, 2 * n_free, radius_m).reshape(n_free, 2, 2)
    h, w = lay.semantic.shape
    size = np.array([w, h]) * lay.resolution_m
    anywhere = lay.origin_m + rng.random((n_any, 2, 2)) * size
    return np.concatenate([free, anywhere])


@pytest.mark.parametrize("name", LAYOUTS)
def test_paths_equal_skimage_mcp(name):
    lay = load_layout(name)
    rng = np.random.default_rng(4)
    for radius_m in (routing.BODY_RADIUS_M, 0.4):
        n_path = 0
        for s, g in _pairs(lay, rng, 120, 40, radius_m):
            try:
                with reference.use_skimage_search():
                    ref = _path_or_error(lay, s, g, radius_m)
            except UnreachableError:  # start or goal too far from free space
                with pytest.raises(UnreachableError, match="free space"):
                    geodesic_path(lay, s, g, radius_m)
                continue
            out = _path_or_error(lay, s, g, radius_m)
            if isinstance(ref, str):
                assert out == ref
            else:
                np.testing.assert_array_equal(out, ref)
                n_path += 1
        assert n_path >= 50  # most pairs are connected


@pytest.mark.parametrize("name", LAYOUTS)
def test_path_cells_equal_mcp_traceback(name):
    lay = load_layout(name)
    rng = np.random.default_rng(5)
    lab = routing.components(lay)
    pts = sample_free_points(lay, rng, 120, routing.BODY_RADIUS_M)
    for s_xy, g_xy in pts.reshape(-1, 2, 2):
        s, g = routing.snap_to_free(lay, s_xy), routing.snap_to_free(lay, g_xy)
        if lab[s[0], s[1]] != lab[g[0], g[1]]:
            for backend in (None, reference.MCPSearch()):
                with pytest.raises(UnreachableError, match="is not reachable from"):
                    routing.path_cells(lay, s, g, routing.BODY_RADIUS_M, search=backend)
            continue
        mcp = reference.mcp(lay, routing.BODY_RADIUS_M)
        mcp.find_costs([tuple(s)], [tuple(g)])
        ref = np.asarray(mcp.traceback(tuple(g)), dtype=np.float64)
        np.testing.assert_array_equal(routing.path_cells(lay, s, g, routing.BODY_RADIUS_M), ref)


@pytest.mark.parametrize("name", LAYOUTS)
def test_distance_fields_equal_skimage_mcp(name):
    lay = load_layout(name)
    rng = np.random.default_rng(6)
    for p in sample_free_points(lay, rng, 6, routing.BODY_RADIUS_M):
        with reference.use_skimage_search():
            ref = geodesic_distance_field(lay, p)
        np.testing.assert_array_equal(geodesic_distance_field(lay, p), ref)


def test_workspace_is_clean_between_layouts_of_different_sizes():
    big, small = load_layout(LAYOUTS[2]), load_layout(LAYOUTS[1])
    rng = np.random.default_rng(7)
    a = sample_free_points(small, rng, 2, routing.BODY_RADIUS_M)
    b = sample_free_points(big, rng, 2, routing.BODY_RADIUS_M)
    first = geodesic_path(small, a[0], a[1])
    geodesic_distance_field(big, b[0])
    geodesic_path(big, b[0], b[1])
    np.testing.assert_array_equal(geodesic_path(small, a[0], a[1]), first)
    ws = search.WORK
    assert np.isinf(ws.cum).all() and (ws.back == -2).all() and (ws.xref == -1).all()
    assert np.isinf(ws.leaf).all() and (ws.heads == -1).all()


@pytest.mark.parametrize("name", [LAYOUTS[0], LAYOUTS[2]])
def test_distance_field_cutoff_keeps_the_near_values(name):
    lay = load_layout(name)
    rng = np.random.default_rng(8)
    for p in sample_free_points(lay, rng, 4, routing.BODY_RADIUS_M):
        full = geodesic_distance_field(lay, p)
        for max_m in (0.0, 2.0, 8.0):
            cut = geodesic_distance_field(lay, p, max_m=max_m)
            np.testing.assert_array_equal(cut, np.where(full <= max_m, full, np.inf))
            with reference.use_skimage_search():
                np.testing.assert_array_equal(geodesic_distance_field(lay, p, max_m=max_m), cut)
    with pytest.raises(ValueError, match="max_m"):
        geodesic_distance_field(lay, p, max_m=-1.0)


def _snap_numpy(lay, xy, radius_m):
    """``snap_to_free`` written with numpy (what the compiled ``_routes.snap`` replicates)."""
    from heronav.geometry import world_to_cell

    free = routing.traversable(lay, radius_m)
    rc = world_to_cell(np.asarray(xy, dtype=np.float64), lay.origin_m, lay.resolution_m)
    h, w = free.shape
    if 0 <= rc[0] < h and 0 <= rc[1] < w and free[rc[0], rc[1]]:
        return rc
    k = int(np.ceil(routing.SNAP_RADIUS_M / lay.resolution_m))
    r0, c0 = max(rc[0] - k, 0), max(rc[1] - k, 0)
    rr, cc = np.nonzero(free[r0 : rc[0] + k + 1, c0 : rc[1] + k + 1])
    if not rr.size:
        return None
    j = int(np.argmin((rr + r0 - rc[0]) ** 2 + (cc + c0 - rc[1]) ** 2))
    return np.array([rr[j] + r0, cc[j] + c0])


@pytest.mark.parametrize("name", [LAYOUTS[1], LAYOUTS[4]])
def test_snap_equals_numpy_formulation(name):
    lay = load_layout(name)
    rng = np.random.default_rng(9)
    h, w = lay.semantic.shape
    size = np.array([w, h]) * lay.resolution_m
    # inside, near and outside the grid (the window clipped by Python slice rules)
    pts = lay.origin_m - 0.6 + rng.random((400, 2)) * (size + 1.2)
    for radius_m in (routing.BODY_RADIUS_M, 0.4):
        for p in pts:
            ref = _snap_numpy(lay, p, radius_m)
            if ref is None:
                with pytest.raises(UnreachableError, match="free space"):
                    routing.snap_to_free(lay, p, radius_m)
            else:
                np.testing.assert_array_equal(routing.snap_to_free(lay, p, radius_m), ref)


def test_snap_takes_one_point():
    lay = load_layout(LAYOUTS[1])
    with pytest.raises(ValueError, match=r"xy: expected one point .* got shape \(3, 2\)"):
        routing.snap_to_free(lay, np.zeros((3, 2)))


def _batch_equals_reference(lay, starts, goals) -> list[np.ndarray | None]:
    """Assert that one ``geodesic_paths`` call gives, pair by pair, what the step-by-step
    reference gives (waypoints or the same error); returns the reference routes (None for an
    error)."""
    batch = routing.geodesic_paths(lay, starts, goals)
    assert len(batch) == len(starts)
    refs: list[np.ndarray | None] = []
    for s, g, out in zip(starts, goals, batch, strict=True):
        try:
            ref = reference.geodesic_path_steps(lay, s, g)
        except UnreachableError as e:
            assert isinstance(out, UnreachableError) and str(out) == str(e)
            refs.append(None)
            continue
        np.testing.assert_array_equal(out, ref)
        refs.append(ref)
    return refs


@pytest.mark.parametrize("name", [LAYOUTS[1], LAYOUTS[4]])
def test_batched_paths_equal_single_queries(name):
    lay = load_layout(name)
    rng = np.random.default_rng(10)
    pairs = _pairs(lay, rng, 40, 20, routing.BODY_RADIUS_M)
    _batch_equals_reference(lay, pairs[:, 0], pairs[:, 1])


@pytest.mark.parametrize("name", [LAYOUTS[0], LAYOUTS[1], LAYOUTS[4]])
def test_routes_across_a_free_box_skip_the_search_and_equal_it(name):
    """Start and goal a short way apart: many span a box of free cells, where ``_routes.paths``
    writes ``[start, goal]`` without searching; every route still equals the searched one."""
    lay = load_layout(name)
    rng = np.random.default_rng(11)
    radius_m = routing.BODY_RADIUS_M
    starts = sample_free_points(lay, rng, 300, radius_m)
    goals = starts + rng.uniform(-1.5, 1.5, starts.shape)
    blocked = ~routing.traversable(lay, radius_m)
    n_box = 0
    for s, g, ref in zip(starts, goals, _batch_equals_reference(lay, starts, goals), strict=True):
        if ref is None:
            continue
        a, b = routing.snap_to_free(lay, s), routing.snap_to_free(lay, g)
        box = blocked[min(a[0], b[0]) : max(a[0], b[0]) + 1, min(a[1], b[1]) : max(a[1], b[1]) + 1]
        if not box.any():
            n_box += 1
            assert len(ref) == 2
    assert n_box >= 30


def _start_goal_by_field(lay, rng, clearance_m, min_m, max_m, radius_m=0.3, max_tries=50):
    """``sample_start_goal`` as it was written on the whole distance field."""
    from heronav.geometry import cell_centres
    from heronav.layouts.sampling import free_cells

    cells = free_cells(lay, max(clearance_m, radius_m))
    lab = routing.components(lay, radius_m)
    for _ in range(max_tries):
        s = cells[int(rng.integers(len(cells)))]
        start = cell_centres(s, lay.origin_m, lay.resolution_m)
        dist = geodesic_distance_field(lay, start, radius_m, max_m=max_m)
        d = dist[cells[:, 0], cells[:, 1]]
        ok = (d >= min_m) & (d <= max_m) & np.isfinite(d)
        ok &= lab[cells[:, 0], cells[:, 1]] == lab[s[0], s[1]]
        idx = np.flatnonzero(ok)
        if idx.size:
            g = cells[idx[int(rng.integers(idx.size))]]
            return start, cell_centres(g, lay.origin_m, lay.resolution_m), float(dist[g[0], g[1]])
    raise ValueError("no pair")


@pytest.mark.parametrize("name", LAYOUTS)
def test_start_goal_pairs_equal_those_drawn_on_the_whole_field(name):
    from heronav.layouts import sample_start_goal

    lay = load_layout(name)
    for seed in range(40):
        for lo, hi in ((2.0, 8.0), (0.0, np.inf), (5.0, 6.0), (0.0, 0.0)):
            a, b = np.random.default_rng(seed), np.random.default_rng(seed)
            try:
                ref = _start_goal_by_field(lay, b, 0.35, lo, hi)
            except ValueError:
                with pytest.raises(ValueError, match="no start/goal pair"):
                    sample_start_goal(lay, a, 0.35, lo, hi, max_tries=50)
                continue
            got = sample_start_goal(lay, a, 0.35, lo, hi)
            for x, y in zip(got, ref, strict=True):
                np.testing.assert_array_equal(x, y)
            assert a.random() == b.random()


@pytest.mark.parametrize("name", [LAYOUTS[0], LAYOUTS[4]])
def test_distances_within_equal_the_cut_field(name):
    from heronav.layouts.sampling import free_cells

    lay = load_layout(name)
    cells = free_cells(lay, 0.3)
    rng = np.random.default_rng(9)
    for p in sample_free_points(lay, rng, 5, routing.BODY_RADIUS_M):
        for lo, hi in ((0.0, np.inf), (1.0, 3.0), (2.0, 8.0)):
            field = geodesic_distance_field(lay, p, max_m=hi)[cells[:, 0], cells[:, 1]]
            want = np.flatnonzero((field >= lo) & (field <= hi) & np.isfinite(field))
            idx, dist = routing.distances_within(lay, p, cells, 0.3, lo, hi)
            np.testing.assert_array_equal(idx, want)
            np.testing.assert_array_equal(dist, field[want])
            with reference.use_skimage_search():
                ref_idx, ref_dist = routing.distances_within(lay, p, cells, 0.3, lo, hi)
            np.testing.assert_array_equal(ref_idx, want)
            np.testing.assert_array_equal(ref_dist, field[want])
    ws = search.WORK
    assert np.isinf(ws.cum).all() and (ws.heads == -1).all() and not (ws.prv == -2).any()
    grown = search.Workspace()
    grown.fit(ws.size + 1000)  # fresh arrays: none may read as a cell already taken
    assert not (grown.prv == -2).any() and np.isinf(grown.cum).all()
