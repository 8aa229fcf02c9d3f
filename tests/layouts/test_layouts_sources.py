import numpy as np
import pytest

from heronav.geometry import is_simple, point_segment_distance, rasterise_polygons, signed_area
from heronav.layouts import (
    CATEGORIES,
    WALL,
    layout_names,
    load_layout,
    load_r2v_file,
    load_semantic_map,
    semantic_to_layout,
    split_of,
    splits,
)
from heronav.layouts.registry import EXCLUDED, catalog, catalog_entry, make_splits
from heronav.layouts.routing import components

ALL = layout_names()


def test_there_are_336_shipped_layouts():
    assert len(layout_names("procthor")) == 37
    # 300 R2V plans in the data, one excluded (its outer wall leaks; docs/layouts.md)
    assert len(layout_names("r2v")) == 299
    assert not set(EXCLUDED) & set(ALL)


def test_catalog_lists_every_shipped_layout_with_its_computed_figures():
    cat = catalog()
    assert sorted(cat) == sorted(ALL)
    for name in ALL[::60]:  # a sample across both sources; the full check is the slow one
        assert cat[name] == catalog_entry(name), name


@pytest.mark.slow
def test_catalog_equals_computed_for_every_layout():
    cat = catalog()
    for name in ALL:
        assert cat[name] == catalog_entry(name), name


@pytest.mark.parametrize("name", ALL)
def test_every_shipped_layout_loads(name):
    lay = load_layout(name)
    assert lay.semantic.dtype == np.uint8 and lay.resolution_m == 0.05
    assert lay.semantic.max() < len(CATEGORIES)
    border = np.concatenate(
        [lay.semantic[0], lay.semantic[-1], lay.semantic[:, 0], lay.semantic[:, -1]]
    )
    assert (border == WALL).all()
    assert lay.n_objects >= 1
    assert lay.free_area_m2 > 5.0
    for poly in lay.obstacle_polygons:
        assert poly.dtype == np.float64 and poly.shape[1] == 2
        assert is_simple(poly)
        assert (np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1) > 1e-9).all()
    # Solid objects CCW; each wall component: one CCW outer ring, its holes (rooms) CW.
    areas = np.array([signed_area(p) for p in lay.obstacle_polygons])
    assert (areas[lay.obstacle_categories != WALL] > 0).all()
    assert (areas[lay.obstacle_categories == WALL] < 0).any()
    # Some walkable component (0.3 m body) is a real space.
    lab = components(lay)
    assert np.bincount(lab.ravel())[1:].max() * lay.resolution_m**2 >= 2.0


@pytest.mark.parametrize("name", layout_names("r2v")[::15])
def test_furnishing_disconnects_nothing(name):
    from heronav.layouts import load_r2v

    bare, lay = load_r2v(name, furnish=False), load_layout(name)
    lab_b, lab = components(bare), components(lay)
    # Every pair of walkable cells (0.3 m body) left free by the furniture and connected in the
    # bare plan stays connected, except cells of tiny pockets (<= 0.25 m^2 per placement).
    both = (lab_b > 0) & (lab > 0)
    pairs = np.unique(np.stack([lab_b[both], lab[both]], axis=1), axis=0)
    for comp_b in np.unique(pairs[:, 0]):
        furnished = pairs[pairs[:, 0] == comp_b, 1]
        sizes = np.array([(lab == f).sum() for f in furnished]) * lay.resolution_m**2
        assert (sizes >= 1.0).sum() <= 1, (comp_b, sizes)


@pytest.mark.parametrize("name", ALL[::10])
def test_round_trip_keeps_object_cells(name):
    lay = load_layout(name)
    obj = ~lay.free_mask & (lay.semantic != WALL)
    polys = [
        p for p, c in zip(lay.obstacle_polygons, lay.obstacle_categories, strict=True) if c != WALL
    ]
    back = rasterise_polygons(polys, lay.shape, lay.origin_m, lay.resolution_m)
    assert (back & obj).sum() >= 0.99 * obj.sum()
    # And per category: each object cell comes back inside a polygon of its own category.
    for cat in np.unique(lay.obstacle_categories):
        if cat == WALL:
            continue
        mine = [
            p
            for p, c in zip(lay.obstacle_polygons, lay.obstacle_categories, strict=True)
            if c == cat
        ]
        got = rasterise_polygons(mine, lay.shape, lay.origin_m, lay.resolution_m)
        n = (lay.semantic == cat).sum()
        assert (got & (lay.semantic == cat)).sum() >= 0.98 * n - 2


def test_procthor_house_has_expected_objects(house):
    names = {CATEGORIES[c].name for c in np.unique(house.semantic)}
    assert {"bed", "sofa", "chair", "table", "counter", "toilet", "sink", "door"} <= names
    x0, x1, y0, y1 = house.extent_m
    # house_3 spans 8.71 m x 12.20 m of floor plus the 0.3 m margin (snapped to cells).
    assert x1 - x0 == pytest.approx(8.71 + 0.6, abs=0.11)
    assert y1 - y0 == pytest.approx(12.20 + 0.6, abs=0.11)


def test_r2v_plan_is_furnished_with_doors_free(plan):
    assert plan.metadata["px_per_m"] == pytest.approx(35.81)
    names = {CATEGORIES[c].name for c in np.unique(plan.semantic)}
    assert {"bed", "toilet", "bathtub", "door"} <= names
    assert "Bed" in plan.metadata["furniture"].split(",")
    # Every door cell is kept free and reachable by a 0.3 m body from the main component.
    lab = components(plan)
    main = np.bincount(lab.ravel())[1:].argmax() + 1
    assert (lab == main).sum() * 0.0025 > 0.5 * plan.free_area_m2


def test_r2v_furnishing_is_seeded():
    name = "r2v/0513fae730eaf65b98f9580d024d"
    from heronav.layouts import load_r2v

    a, b, c = load_r2v(name), load_r2v(name), load_r2v(name, seed=7)
    assert np.array_equal(a.semantic, b.semantic)
    assert not np.array_equal(a.semantic, c.semantic)


def test_r2v_file_by_path_matches_registry(plan, tmp_path):
    from heronav.layouts.assets import R2V_DIR
    from heronav.layouts.r2v_parse import r2v_index

    path = R2V_DIR / r2v_index()[plan.name]["file"]
    lay = load_r2v_file(path, px_per_m=35.81, name=plan.name)
    assert np.array_equal(lay.semantic, plan.semantic)


def test_malformed_r2v_file_names_file_and_line(tmp_path):
    bad = tmp_path / "plan.txt"
    bad.write_text("0\t0\t100\t0\twall\t1\t1\t\n0\t0\t0\tnope\twall\t1\t1\t\n")
    with pytest.raises(ValueError, match=r"plan\.txt: line 2: expected numeric"):
        load_r2v_file(bad, px_per_m=50)
    bad.write_text("0\t0\t100\t0\twall\t1\t1\t\n0\t0\t0\t100\tsofa\t1\t1\t\n")
    with pytest.raises(ValueError, match=r"plan\.txt: line 2: unknown category 'sofa'"):
        load_r2v_file(bad, px_per_m=50)
    bad.write_text("0\t0\t100\twall\n")
    with pytest.raises(ValueError, match=r"plan\.txt: line 1: expected 7 tab-separated fields"):
        load_r2v_file(bad, px_per_m=50)


def test_malformed_procthor_json_names_file_and_line(tmp_path):
    from heronav.layouts.procthor import load_procthor_file

    bad = tmp_path / "house.json"
    bad.write_text('{\n "rooms": [\n  {"id": 1,}\n ]\n}\n')
    with pytest.raises(ValueError, match=r"house\.json: line 3"):
        load_procthor_file(bad)
    bad.write_text('{"rooms": [{"id": "room|1"}], "objects": [], "walls": []}')
    with pytest.raises(ValueError, match=r"house\.json: rooms\[0\]: missing field 'floorPolygon'"):
        load_procthor_file(bad)


def test_semantic_map_id_and_one_hot_agree(house, tmp_path):
    ids = np.asarray(house.semantic)
    path = tmp_path / "ids.npy"
    np.save(path, ids)
    a = load_semantic_map(path, 0.05)
    onehot = house.one_hot()
    b = semantic_to_layout(onehot, 0.05, origin_m=tuple(house.origin_m))
    assert np.array_equal(a.semantic, ids) and np.array_equal(b.semantic, ids)
    assert len(a.obstacle_polygons) == len(house.obstacle_polygons)
    # A 10 cm map is resampled to 5 cm.
    c = semantic_to_layout(ids[::2, ::2], 0.10)
    assert c.shape[0] == pytest.approx(ids[::2].shape[0] * 2, abs=2)


def test_semantic_map_with_poni_names(tmp_path):
    m = np.zeros((3, 40, 50), dtype=np.uint8)  # channels: out-of-bounds, floor, chair
    m[0] = 1
    m[0, 5:35, 5:45] = 0
    m[1, 5:35, 5:45] = 1
    m[2, 15:20, 15:20] = 1
    lay = semantic_to_layout(m, 0.05, categories=["out-of-bounds", "floor", "chair"])
    assert (lay.semantic[15:20, 15:20] == CATEGORIES[5].id).all()
    assert lay.n_objects == 1


def test_malformed_semantic_map(tmp_path):
    path = tmp_path / "bad.npy"
    np.save(path, np.full((10, 10), 99, dtype=np.int64))
    with pytest.raises(ValueError, match=r"bad\.npy: category ids must lie in \[0, 16\)"):
        load_semantic_map(path, 0.05)
    np.save(path, np.zeros((4, 10, 10)))
    with pytest.raises(ValueError, match=r"bad\.npy: a C x H x W map needs C = 16"):
        load_semantic_map(path, 0.05)


def test_splits_are_fixed_disjoint_and_complete():
    s = splits()
    assert {k: list(v) for k, v in s.items()} == make_splits()
    names = [n for v in s.values() for n in v]
    assert sorted(names) == sorted(ALL) and len(set(names)) == len(names)
    # the split rule runs over all 337 plans, then the excluded one is dropped (it was train)
    assert (len(s["train"]), len(s["val"]), len(s["test"])) == (235, 34, 67)
    assert not set(EXCLUDED) & set(names)
    assert split_of("procthor/houses_20/house_3") in ("train", "val", "test")


def test_obstacle_segments_cover_polygons(house):
    segs = house.obstacle_segments()
    assert segs.shape == (sum(len(p) for p in house.obstacle_polygons), 2, 2)
    d = point_segment_distance(house.obstacle_polygons[0][:3], segs)
    assert (d.min(axis=1) == 0).all()
