"""ProcTHOR houses -> ``Layout`` (paper section 4.2; furnished homes with semantic object types).

House JSON frame: Unity metres, floor plane ``(x, z)``; we map ``(x, z) -> (x, y)``. Walls are
zero-thickness planes drawn as ``WALL_THICKNESS_M`` bands; door openings are cut through them;
floor objects (bottom below 0.1 m) are rasterised as their rotated bounding-box footprints.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from pathlib import Path
from typing import Any

import numpy as np

from heronav.geometry import rasterise_polygon, segment_band
from heronav.layouts.assets import PROCTHOR_DIR, asset_footprints, read_json
from heronav.layouts.categories import CATEGORY_IDS, DOOR, FLOOR, PROCTHOR_TYPES, WALL
from heronav.layouts.layout import RESOLUTION_M, Layout, build_layout

WALL_THICKNESS_M: float = 0.10
"""Drawn wall thickness (ProcTHOR walls have none)."""
MARGIN_M: float = 0.3
"""Exterior margin around the house in the grid."""
MAX_EXTENT_M: float = 200.0
"""Largest side of a house's floor plan (ProcTHOR's are under 30 m); a file past it is refused
rather than rasterised into a grid of gigabytes."""
FLOOR_OBJECT_MAX_BOTTOM_M: float = 0.1
"""Objects whose bottom is higher than this are not floor obstacles (paintings, wall TVs)."""
STANDING_TV_MAX_BOTTOM_M: float = 1.2
"""Televisions below this stand on furniture and are drawn (category ``tv``) over it."""

HOUSE_FILES: dict[str, tuple[str, int | None]] = {
    **{
        f"procthor/houses_20/house_{i}": (f"zhiyuan-gao_procthor/houses_20/house_{i}.json", None)
        for i in range(20)
    },
    **{
        f"procthor/klbr/house_{i}": (f"zhiyuan-gao_procthor/klbr/house_{i}.json", None)
        for i in (0, 8, 9, 10, 11, 12)
    },
    "procthor/house_100": ("zhiyuan-gao_procthor/house_100.json", None),
    **{
        f"procthor/hallway/house_{i}": ("michael-quinlan_procthor/hallway_houses.json", i)
        for i in range(10)
    },
}
"""Registry name -> (file under ``data/procthor_houses/houses``, index in a JSON list or None)."""


def _xz(p: dict[str, Any], where: str = "point") -> tuple[float, float]:
    return _number(p, "x", where), _number(p, "z", where)


def _field(obj: dict[str, Any], key: str, where: str) -> Any:
    if not isinstance(obj, dict) or key not in obj:
        raise ValueError(f"{where}: missing field {key!r}")
    return obj[key]


def _list(obj: dict[str, Any], key: str, where: str) -> list[Any]:
    value = _field(obj, key, where)
    if not isinstance(value, list):
        raise ValueError(f"{where}: field {key!r} must be a list, got {type(value).__name__}")
    return value


def _number(obj: dict[str, Any], key: str, where: str) -> float:
    value = _field(obj, key, where)
    try:
        number = float(value) if not isinstance(value, bool | str) else math.nan
    except (TypeError, OverflowError):
        number = math.nan
    if not math.isfinite(number):
        raise ValueError(f"{where}.{key}: expected a finite number, got {value!r:.60}")
    return number


def _points(poly: Any, where: str) -> list[tuple[float, float]]:
    """``(x, z)`` of a list of ``{x, y, z}`` points (ValueError naming ``where``)."""
    if not isinstance(poly, list):
        raise ValueError(f"{where}: expected a list of {{x, y, z}} points, got {poly!r:.60}")
    return [_xz(p, f"{where}[{i}]") for i, p in enumerate(poly)]


def house_to_layout(house: dict[str, Any], *, name: str, where: str) -> Layout:
    """Rasterise one ProcTHOR house dict.

    Args:
        house: the parsed house JSON (schema 1.0.0).
        name: layout name.
        where: file description used in error messages.

    Returns:
        The layout (source ``"procthor"``).

    Raises:
        ValueError: on a missing field or unknown asset, naming the file and the field.
    """
    res = RESOLUTION_M
    rooms = _list(house, "rooms", where)
    if not rooms:
        raise ValueError(f"{where}: field 'rooms' is empty; expected at least one room")
    floor_polys = []
    for i, room in enumerate(rooms):
        poly = _field(room, "floorPolygon", f"{where}: rooms[{i}]")
        pw = f"{where}: rooms[{i}].floorPolygon"
        floor_polys.append(np.array(_points(poly, pw), dtype=np.float64).reshape(-1, 2))
        if len(floor_polys[-1]) < 3:
            raise ValueError(
                f"{where}: rooms[{i}].floorPolygon: expected at least 3 points, "
                f"got {len(floor_polys[-1])}"
            )
    pts = np.concatenate(floor_polys)
    lo = pts.min(axis=0) - MARGIN_M
    hi = pts.max(axis=0) + MARGIN_M
    if np.any(hi - lo > MAX_EXTENT_M + 2 * MARGIN_M):
        raise ValueError(
            f"{where}: the rooms span {np.round(hi - lo - 2 * MARGIN_M, 1).tolist()} m; "
            f"expected at most {MAX_EXTENT_M} m a side"
        )
    origin = np.floor(lo / res) * res
    w, h = (int(v) for v in np.ceil((hi - origin) / res))
    shape = (h, w)
    sem = np.full(shape, WALL, dtype=np.uint8)
    room_idx = np.full(shape, -1, dtype=np.int16)
    room_types = []
    room_ids = {}
    for i, (room, poly) in enumerate(zip(rooms, floor_polys, strict=True)):
        rr, cc = rasterise_polygon(poly, shape, origin, res)
        sem[rr, cc] = FLOOR
        room_idx[rr, cc] = i
        room_types.append(str(room.get("roomType", "Room")))
        if isinstance(room.get("id"), Hashable):
            room_ids[room.get("id")] = i

    footprints = asset_footprints()
    objects = []
    for k, obj in enumerate(_list(house, "objects", where)):
        ow = f"{where}: objects[{k}]"
        asset_id = _field(obj, "assetId", ow)
        if not isinstance(asset_id, str) or asset_id not in footprints:
            raise ValueError(
                f"{ow}.assetId: unknown asset {asset_id!r} (not in asset-database.json)"
            )
        otype, sx, sy, sz = footprints[asset_id]
        pos = _field(obj, "position", ow)
        rotation = _field(obj, "rotation", ow)
        if not isinstance(rotation, dict):
            raise ValueError(f"{ow}.rotation: expected an {{x, y, z}} object, got {rotation!r:.60}")
        yaw = _number(rotation, "y", f"{ow}.rotation") if "y" in rotation else 0.0
        bottom = _number(pos, "y", f"{ow}.position") - sy / 2.0
        if otype == "Television":
            if bottom >= STANDING_TV_MAX_BOTTOM_M:
                continue
        elif bottom > FLOOR_OBJECT_MAX_BOTTOM_M:
            continue
        cat = CATEGORY_IDS[PROCTHOR_TYPES.get(otype, "other")]
        # Unity's positive yaw turns clockwise seen from above in (x, z): the CCW angle is -yaw.
        a = -np.deg2rad(yaw)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        half = np.array([[-sx, -sz], [sx, -sz], [sx, sz], [-sx, sz]]) / 2.0
        poly = np.asarray(_xz(pos, f"{ow}.position")) + half @ rot.T
        objects.append((otype == "Television", -sx * sz, cat, poly))
    # Large objects first so the small ones on or beside them stay visible; standing TVs last.
    for _, _, cat, poly in sorted(objects, key=lambda o: (o[0], o[1])):
        rr, cc = rasterise_polygon(poly, shape, origin, res)
        sem[rr, cc] = cat

    walls = {}
    for k, wall in enumerate(_list(house, "walls", where)):
        ww = f"{where}: walls[{k}]"
        poly = _field(wall, "polygon", ww)
        xz = _points(poly, f"{ww}.polygon")
        base = [
            q for i, q in enumerate(xz) if abs(_number(poly[i], "y", f"{ww}.polygon[{i}]")) < 1e-6
        ]
        if len(base) != 2:
            raise ValueError(f"{ww}.polygon: expected two floor vertices (y = 0)")
        wall_id = _field(wall, "id", ww)
        if not isinstance(wall_id, str):
            raise ValueError(f"{ww}.id: expected a string, got {wall_id!r:.60}")
        walls[wall_id] = np.array(base)
        if wall.get("empty", False):
            continue
        rr, cc = rasterise_polygon(
            segment_band(base[0], base[1], WALL_THICKNESS_M, WALL_THICKNESS_M / 2),
            shape,
            origin,
            res,
        )
        sem[rr, cc] = WALL

    doors = house.get("doors", [])
    if not isinstance(doors, list):
        raise ValueError(f"{where}: field 'doors' must be a list, got {type(doors).__name__}")
    for k, door in enumerate(doors):
        dw = f"{where}: doors[{k}]"
        if not isinstance(door, dict):
            raise ValueError(f"{dw}: expected an object, got {door!r:.60}")
        r0, r1 = door.get("room0"), door.get("room1")
        if (
            not isinstance(r0, Hashable)
            or not isinstance(r1, Hashable)
            or r0 not in room_ids
            or r1 not in room_ids
            or r0 == r1
            or "exterior" in str(door.get("wall1"))
        ):
            continue  # a door to the outside leads nowhere an agent may go
        wall_id = _field(door, "wall0", dw)
        if not isinstance(wall_id, str) or wall_id not in walls:
            raise ValueError(f"{dw}.wall0: unknown wall id {wall_id!r}")
        hole = _field(door, "holePolygon", dw)
        if not isinstance(hole, list) or len(hole) < 2:
            raise ValueError(f"{dw}.holePolygon: expected a list of two {{x, y, z}} points")
        a, b = walls[wall_id]
        # holePolygon x runs along the wall from the start point encoded in the wall id.
        try:
            start = np.array([float(v) for v in wall_id.split("|")[2:4]])
        except ValueError as err:
            raise ValueError(f"{dw}.wall0: {wall_id!r} is not 'wall|room|x0|z0|x1|z1'") from err
        if start.shape != (2,):
            raise ValueError(f"{dw}.wall0: {wall_id!r} is not 'wall|room|x0|z0|x1|z1'")
        end = b if np.allclose(a, start, atol=0.02) else a
        u = (end - start) / np.linalg.norm(end - start)
        p0 = start + u * _number(hole[0], "x", f"{dw}.holePolygon[0]")
        p1 = start + u * _number(hole[1], "x", f"{dw}.holePolygon[1]")
        band = segment_band(p0, p1, WALL_THICKNESS_M + 4 * res)
        rr, cc = rasterise_polygon(band, shape, origin, res)
        on_wall = sem[rr, cc] == WALL
        sem[rr[on_wall], cc[on_wall]] = DOOR

    return build_layout(
        name=name,
        source="procthor",
        semantic=sem,
        origin_m=origin,
        rooms=room_idx,
        room_types=tuple(room_types),
        metadata={"file": where},
    )


def load_procthor_file(
    path: str | Path, index: int | None = None, name: str | None = None
) -> Layout:
    """Load a ProcTHOR house JSON file (a house, or a list of houses with ``index``)."""
    path = Path(path)
    try:
        data = read_json(path)
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not UTF-8 text (byte {err.start}); expected JSON") from err
    where = str(path)
    if isinstance(data, list):
        if index is None:
            raise ValueError(f"{path}: the file holds a list of houses; pass index")
        if isinstance(index, bool) or not isinstance(index, int | np.integer):
            raise ValueError(f"{path}: index must be an integer, got {index!r}")
        if not 0 <= index < len(data):
            raise ValueError(f"{path}: index {index} out of range [0, {len(data)})")
        data = data[index]
        where = f"{path}[{index}]"
    elif not isinstance(data, dict):
        raise ValueError(f"{path}: expected a house object or a list of houses")
    return house_to_layout(data, name=name or path.stem, where=where)


def load_procthor(name: str) -> Layout:
    """Load a shipped ProcTHOR house by registry name (``HOUSE_FILES``)."""
    if name not in HOUSE_FILES:
        raise ValueError(f"unknown ProcTHOR house {name!r}; expected one of {sorted(HOUSE_FILES)}")
    rel, index = HOUSE_FILES[name]
    return load_procthor_file(PROCTHOR_DIR / "houses" / rel, index=index, name=name)
