"""Malformed ProcTHOR house JSON (``heronav.layouts.procthor``): invalid JSON, missing keys and
wrong types each give a ``ValueError`` naming the file and the field."""

import json
import math
from typing import Any

import pytest

from heronav.layouts import DOOR, FLOOR, load_procthor_file
from heronav.layouts.procthor import MAX_EXTENT_M


def _pt(x: float, z: float, y: float = 0.0) -> dict[str, float]:
    return {"x": x, "y": y, "z": z}


def _edited(house: dict[str, Any], edit: tuple) -> dict[str, Any]:
    """``house`` with ``("set", path, value)`` or ``("drop", path)`` applied."""
    op, path, *value = edit
    node = house
    for k in path[:-1]:
        node = node[k]
    if op == "set":
        node[path[-1]] = value[0]
    else:
        del node[path[-1]]
    return house


# (the file's text, or an edit of the small house: ("set", path, value) or ("drop", path);
# words the message must hold after the file name)
CASES = {
    "empty": ("", ["invalid JSON", "line 1 column 1"]),
    "unclosed": ('{"rooms": [', ["invalid JSON", "line 1"]),
    "trailing_comma": ('{\n "rooms": [],\n}\n', ["invalid JSON", "line 3"]),
    "single_quotes": ("{'rooms': []}", ["invalid JSON"]),
    "number": ("3", ["expected a house object or a list of houses"]),
    "null": ("null", ["expected a house object"]),
    "string": ('"house"', ["expected a house object"]),
    "list_without_index": ("[{}]", ["list of houses; pass index"]),
    "no_rooms": ("{}", ["missing field 'rooms'"]),
    "rooms_empty": ('{"rooms": []}', ["field 'rooms' is empty"]),
    "rooms_null": (("set", ("rooms",), None), ["field 'rooms' must be a list"]),
    "rooms_number": (("set", ("rooms",), 5), ["field 'rooms' must be a list, got int"]),
    "rooms_mapping": (("set", ("rooms",), {"a": 1}), ["'rooms' must be a list, got dict"]),
    "room_is_string": (("set", ("rooms", 0), "room|1"), ["rooms[0]: missing field"]),
    "no_floor": (("drop", ("rooms", 1, "floorPolygon")), ["rooms[1]: missing field"]),
    "floor_null": (
        ("set", ("rooms", 0, "floorPolygon"), None),
        ["rooms[0].floorPolygon: expected a list of {x, y, z} points, got None"],
    ),
    "floor_empty": (("set", ("rooms", 0, "floorPolygon"), []), ["at least 3 points"]),
    "floor_two_points": (
        ("set", ("rooms", 0, "floorPolygon"), [_pt(0, 0), _pt(1, 1)]),
        ["rooms[0].floorPolygon: expected at least 3 points, got 2"],
    ),
    "point_is_list": (
        ("set", ("rooms", 0, "floorPolygon", 1), [3, 0, 0]),
        ["rooms[0].floorPolygon[1]: missing field 'x'"],
    ),
    "point_without_z": (
        ("set", ("rooms", 1, "floorPolygon", 2), {"x": 1, "y": 0}),
        ["rooms[1].floorPolygon[2]: missing field 'z'"],
    ),
    "coordinate_string": (
        ("set", ("rooms", 0, "floorPolygon", 0, "x"), "0"),
        ["rooms[0].floorPolygon[0].x: expected a finite number, got '0'"],
    ),
    "coordinate_bool": (
        ("set", ("rooms", 0, "floorPolygon", 0, "z"), True),
        ["floorPolygon[0].z: expected a finite number, got True"],
    ),
    "coordinate_nan": (
        ("set", ("rooms", 0, "floorPolygon", 3, "x"), math.nan),
        ["rooms[0].floorPolygon[3].x: expected a finite number, got nan"],
    ),
    "coordinate_infinite": (
        ("set", ("rooms", 0, "floorPolygon", 3, "z"), -math.inf),
        ["floorPolygon[3].z: expected a finite number, got -inf"],
    ),
    "coordinate_huge_int": (
        ("set", ("rooms", 0, "floorPolygon", 3, "z"), 10**400),
        ["floorPolygon[3].z: expected a finite number"],
    ),
    "huge_extent": (
        ("set", ("rooms", 1, "floorPolygon", 1, "x"), 1e9),
        ["the rooms span", f"at most {MAX_EXTENT_M} m a side"],
    ),
    "no_objects": (("drop", ("objects",)), ["missing field 'objects'"]),
    "objects_number": (("set", ("objects",), 3), ["field 'objects' must be a list"]),
    "object_unknown_asset": (
        ("set", ("objects",), [{"assetId": "Sofa_999"}]),
        ["objects[0].assetId: unknown asset 'Sofa_999'"],
    ),
    "object_asset_is_list": (
        ("set", ("objects",), [{"assetId": ["Sofa"]}]),
        ["objects[0].assetId: unknown asset ['Sofa']"],
    ),
    "object_without_asset": (("set", ("objects",), [{}]), ["objects[0]: missing field"]),
    "no_walls": (("drop", ("walls",)), ["missing field 'walls'"]),
    "walls_string": (("set", ("walls",), "four"), ["field 'walls' must be a list"]),
    "wall_without_polygon": (("drop", ("walls", 2, "polygon")), ["walls[2]: missing"]),
    "wall_point_without_y": (
        ("set", ("walls", 0, "polygon", 1), {"x": 3, "z": 0}),
        ["walls[0].polygon[1]: missing field 'y'"],
    ),
    "wall_three_floor_vertices": (
        ("set", ("walls", 0, "polygon", 2, "y"), 0.0),
        ["walls[0].polygon: expected two floor vertices (y = 0)"],
    ),
    "wall_id_number": (("set", ("walls", 1, "id"), 7), ["walls[1].id: expected a string"]),
    "doors_mapping": (("set", ("doors",), {"a": 1}), ["field 'doors' must be a list"]),
    "door_is_string": (("set", ("doors", 0), "door"), ["doors[0]: expected an object"]),
    "door_unknown_wall": (
        ("set", ("doors", 0, "wall0"), "wall|9|0|0|1|1"),
        ["doors[0].wall0: unknown wall id 'wall|9|0|0|1|1'"],
    ),
    "door_wall_is_list": (
        ("set", ("doors", 0, "wall0"), ["wall"]),
        ["doors[0].wall0: unknown wall id ['wall']"],
    ),
    "door_without_hole": (
        ("drop", ("doors", 0, "holePolygon")),
        ["doors[0]: missing field 'holePolygon'"],
    ),
    "door_hole_one_point": (
        ("set", ("doors", 0, "holePolygon"), [_pt(1, 0)]),
        ["doors[0].holePolygon: expected a list of two"],
    ),
    "door_hole_x_string": (
        ("set", ("doors", 0, "holePolygon", 1, "x"), "2"),
        ["doors[0].holePolygon[1].x: expected a finite number"],
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_malformed_house_names_file_and_field(case, small_house, tmp_path):
    edit, words = CASES[case]
    path = tmp_path / f"{case}.json"
    path.write_text(edit if isinstance(edit, str) else json.dumps(_edited(small_house(), edit)))
    with pytest.raises(ValueError) as err:
        load_procthor_file(path)
    msg = str(err.value)
    assert type(err.value) is ValueError and msg.startswith(f"{path}: "), msg
    for w in words:
        assert w in msg, (w, msg)


def test_the_house_the_cases_spoil_loads_with_its_door(small_house, tmp_path):
    path = tmp_path / "house.json"
    path.write_text(json.dumps(small_house()))
    lay = load_procthor_file(path)
    assert lay.free_area_m2 == pytest.approx(18.0, rel=0.1)  # two 3 x 3 m rooms
    assert (lay.semantic == DOOR).sum() > 0 and (lay.semantic == FLOOR).sum() > 0


@pytest.mark.parametrize(
    ("index", "words"),
    [(None, "pass index"), (1, "index 1 out of range [0, 1)"), (-1, "index -1 out of range"),
     ("0", "index must be an integer, got '0'"), (0.0, "index must be an integer"),
     (True, "index must be an integer")],
)  # fmt: skip
def test_a_bad_index_into_a_list_of_houses_is_named(index, words, small_house, tmp_path):
    path = tmp_path / "houses.json"
    path.write_text(json.dumps([small_house()]))
    with pytest.raises(ValueError) as err:
        load_procthor_file(path, index=index)
    assert str(err.value).startswith(f"{path}: ") and words in str(err.value)


@pytest.mark.parametrize(
    "data", [b"\xff\xfe{\x00}\x00", b'{"rooms": "\xe9"}'], ids=["utf16", "latin1"]
)
def test_a_file_that_is_not_utf8_names_itself(data, tmp_path):
    path = tmp_path / "house.json"
    path.write_bytes(data)
    with pytest.raises(
        ValueError, match=r"house\.json: not UTF-8 text \(byte \d+\); expected JSON"
    ):
        load_procthor_file(path)


def test_a_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError) as err:
        load_procthor_file(tmp_path / "none.json")
    assert err.value.filename == str(tmp_path / "none.json")
