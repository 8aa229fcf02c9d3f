import numpy as np
import pytest

from heronav.geometry import (
    clean_ring,
    is_simple,
    mask_to_polygons,
    orient,
    point_segment_distance,
    rasterise_polygons,
    segment_is_clear,
    signed_area,
    world_to_cell,
)


def test_signed_area_and_orientation():
    sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    assert signed_area(sq) == pytest.approx(2.0)
    assert signed_area(orient(sq, ccw=False)) == pytest.approx(-2.0)
    assert signed_area(orient(sq[::-1], ccw=True)) == pytest.approx(2.0)


def test_clean_ring_drops_duplicates_and_collinear():
    ring = np.array([[0, 0], [1, 0], [1, 0], [2, 0], [2, 2], [0, 2], [0, 0]], dtype=float)
    out = clean_ring(ring)
    assert len(out) == 4
    assert is_simple(out)


def test_is_simple_rejects_bowtie():
    assert not is_simple(np.array([[0, 0], [1, 1], [1, 0], [0, 1]], dtype=float))


def test_point_segment_distance():
    seg = np.array([[[0.0, 0.0], [2.0, 0.0]]])
    d = point_segment_distance(np.array([[1.0, 1.0], [3.0, 0.0], [-1.0, -1.0]]), seg)[:, 0]
    np.testing.assert_allclose(d, [1.0, 1.0, np.sqrt(2)])


def test_world_to_cell_frame():
    # Cell [row, col] covers origin + (col, row) * res: x picks the column, y the row.
    rc = world_to_cell(np.array([1.26, 2.01]), np.array([1.0, 2.0]), 0.05)
    assert rc.tolist() == [0, 5]


def test_segment_is_clear():
    blocked = np.zeros((10, 10), dtype=bool)
    blocked[5, :8] = True
    assert not segment_is_clear(blocked, np.array([1.5, 1.5]), np.array([8.5, 1.5]))
    assert segment_is_clear(blocked, np.array([1.5, 8.5]), np.array([8.5, 8.5]))


def _shapes():
    yy, xx = np.mgrid[:60, :80]
    m = np.zeros((60, 80), dtype=bool)
    m[10:20, 10:30] = True
    m[30:50, 40:70] = True
    m[35:45, 50:60] = False
    m |= (yy - 12) ** 2 + (xx - 60) ** 2 < 64
    m[50:58, 5:13] = np.eye(8, dtype=bool) | np.eye(8, dtype=bool)[::-1]
    return m


def test_mask_to_polygons_rectangle_is_exact_cell_boundary():
    m = np.zeros((20, 20), dtype=bool)
    m[2:5, 3:9] = True  # rows 2-4 (y), cols 3-8 (x)
    (reg,) = mask_to_polygons(m, np.array([10.0, 20.0]), 0.5)
    assert reg.n_cells == 18
    assert len(reg.outer) == 4 and signed_area(reg.outer) == pytest.approx(6 * 3 * 0.25)
    lo, hi = reg.outer.min(axis=0), reg.outer.max(axis=0)
    np.testing.assert_allclose(lo, [10.0 + 3 * 0.5, 20.0 + 2 * 0.5])
    np.testing.assert_allclose(hi, [10.0 + 9 * 0.5, 20.0 + 5 * 0.5])


def test_mask_to_polygons_closed_simple_oriented_and_round_trip():
    m = _shapes()
    regs = mask_to_polygons(m, np.zeros(2), 0.05, tolerance_cells=0.75)
    assert len(regs) == 4
    back = np.zeros_like(m)
    for reg in regs:
        assert is_simple(reg.outer) and signed_area(reg.outer) > 0
        assert (np.linalg.norm(np.diff(reg.outer, axis=0), axis=1) > 0).all()
        for hole in reg.holes:
            assert is_simple(hole) and signed_area(hole) < 0
        inside = rasterise_polygons([reg.outer], m.shape, np.zeros(2), 0.05)
        for hole in reg.holes:
            inside &= ~rasterise_polygons([hole], m.shape, np.zeros(2), 0.05)
        back |= inside
    assert (back & m).sum() / m.sum() >= 0.99
    assert (back & ~m).sum() / m.sum() <= 0.02
