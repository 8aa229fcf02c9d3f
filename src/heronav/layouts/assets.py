"""Vendored data: paths, the ProcTHOR asset database and placement annotations.

The data lives in ``heronav/layouts/data`` with each source's LICENSE and README (ProcTHOR:
Apache-2.0; R2V: MIT).
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Any

DATA_DIR: Path = Path(__file__).resolve().parent / "data"
PROCTHOR_DIR: Path = DATA_DIR / "procthor_houses"
R2V_DIR: Path = DATA_DIR / "r2v_floorplans"


def read_json(path: Path) -> Any:
    """Parse a JSON file; a syntax error becomes ``ValueError`` naming the file and line."""
    text = Path(path).read_text(encoding="utf-8")
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(
            f"{path}: line {err.lineno} column {err.colno}: invalid JSON ({err.msg})"
        ) from err


@lru_cache(maxsize=1)
def asset_footprints() -> dict[str, tuple[str, float, float, float]]:
    """``assetId -> (objectType, size_x, size_y, size_z)`` from ProcTHOR's asset database."""
    db = read_json(PROCTHOR_DIR / "databases" / "asset-database.json")
    out: dict[str, tuple[str, float, float, float]] = {}
    for object_type, assets in db.items():
        for a in assets:
            bb = a["boundingBox"]
            out[a["assetId"]] = (object_type, float(bb["x"]), float(bb["y"]), float(bb["z"]))
    return out


@lru_cache(maxsize=1)
def assets_by_type() -> dict[str, list[tuple[str, float, float, float]]]:
    """``objectType -> [(assetId, size_x, size_y, size_z), ...]`` sorted by assetId."""
    by: dict[str, list[tuple[str, float, float, float]]] = {}
    for asset_id, (t, x, y, z) in sorted(asset_footprints().items()):
        by.setdefault(t, []).append((asset_id, x, y, z))
    return by


@lru_cache(maxsize=1)
def placement_annotations() -> dict[str, dict[str, Any]]:
    """ProcTHOR's ``placement-annotations.json``: property -> {objectType: value}."""
    return read_json(PROCTHOR_DIR / "databases" / "placement-annotations.json")
