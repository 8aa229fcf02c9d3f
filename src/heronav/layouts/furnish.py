"""Rule-based furnishing of R2V plans from ProcTHOR's placement annotations and asset sizes.

Per room (types mapped by ``r2v.ROOM_TYPES``): a few anchor objects per room type, then fillers
drawn with the annotation weights ``in<Room>s`` (1 allowed, 2 preferred) among floor, non
pickupable types. Each object takes the footprint of a random asset of its type
(``asset-database.json``) and an anchor allowed by its annotations (``inCorner``, ``onEdge``:
back against a wall; ``inMiddle``: at least ``MIDDLE_CLEARANCE_M`` from everything). Hard
constraints: no overlap with walls, fixtures, furniture or the doorway zones (door width x
``DOOR_ZONE_M`` on both sides); the ``PASSAGE_WIDTH_M`` passage network, and the free space
inflated by the body radius, keep every doorway connected to the doorways it reached before; no
room loses walkable floor to a cut-off pocket.
Dining tables get chairs on their long sides, as ProcTHOR's table-chair groups.
"""

from __future__ import annotations

import hashlib

import cv2
import numpy as np

from heronav.geometry import clearance_cells, rasterise_polygon
from heronav.layouts.assets import assets_by_type, placement_annotations
from heronav.layouts.categories import CATEGORY_IDS, FLOOR, PROCTHOR_TYPES, WALL
from heronav.layouts.layout import RESOLUTION_M
from heronav.layouts.r2v import PlanStructure

PASSAGE_WIDTH_M: float = 0.8
"""Width of the passage network kept free (a 0.6 m body plus margin)."""
BODY_RADIUS_M: float = 0.3
DOOR_ZONE_M: float = 0.9
"""Depth kept free on each side of a doorway."""
MIDDLE_CLEARANCE_M: float = 0.6
"""Free ring around an ``inMiddle`` object."""
MAX_COVERAGE: dict[str, float] = {"Bedroom": 0.40, "LivingRoom": 0.30, "Kitchen": 0.25}
"""Furniture may cover at most this fraction of a room's floor (ProcTHOR rooms: about 0.2-0.35)."""
ANCHORS: dict[str, tuple[str, ...]] = {
    "Bedroom": ("Bed", "Dresser", "Desk"),
    "LivingRoom": ("Sofa", "TVStand", "CoffeeTable", "ShelvingUnit"),
    "Kitchen": ("Fridge", "DiningTable", "ShelvingUnit"),
}
"""Objects tried first, in order, per room type (the objects that define the room)."""
EXCLUDED_TYPES: frozenset[str] = frozenset(
    {
        "CounterTop",
        "Sink",
        "Toilet",
        "Television",
        "Doorway",
        "Doorframe",
        "Window",
        "Painting",
        "DogBed",
    }
)
"""Fixtures the plans already carry, wall items, and pet beds (not furniture people use)."""
MAX_OBJECTS_PER_ROOM: int = 8
ATTEMPTS_PER_OBJECT: int = 6


def stable_seed(name: str) -> int:
    """A seed from a name that is stable across processes and platforms (SHA-256)."""
    return int.from_bytes(hashlib.sha256(name.encode("utf-8")).digest()[:4], "little")


def _candidate_types(room_type: str) -> list[tuple[str, float]]:
    ann = placement_annotations()
    key = f"in{room_type}s"
    out = []
    for t, weight in sorted(ann[key].items()):
        if not weight or t in EXCLUDED_TYPES or t not in assets_by_type():
            continue
        if not ann["onFloor"].get(t) or ann["isPickupable"].get(t):
            continue
        out.append((t, float(weight)))
    return out


def _anchors_allowed(t: str) -> list[str]:
    ann = placement_annotations()
    allowed = [a for a in ("inCorner", "onEdge", "inMiddle") if ann[a].get(t)]
    return allowed or ["onEdge"]


def _box_sum(integral: np.ndarray, h: int, w: int) -> np.ndarray:
    """Sum over every h x w window (top-left indexed) from a zero-padded integral image."""
    return integral[h:, w:] - integral[:-h, w:] - integral[h:, :-w] + integral[:-h, :-w]


class _Planner:
    """Grid state while furnishing one plan."""

    def __init__(self, st: PlanStructure, rng: np.random.Generator) -> None:
        self.st = st
        self.rng = rng
        self.sem = st.semantic.copy()
        self.reserved = np.zeros(self.sem.shape, dtype=bool)
        res = RESOLUTION_M
        h, w = self.sem.shape
        for d in st.doorways:
            half_w = d.width_m / 2 + 0.05
            corners = [
                d.centre + s1 * half_w * d.tangent + s2 * DOOR_ZONE_M * d.normal
                for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))
            ]
            rr, cc = rasterise_polygon(np.array(corners), (h, w), st.origin_m, res)
            self.reserved[rr, cc] = True
        anchors = []
        for d in st.doorways:
            for s in (-1.0, 1.0):
                p = d.centre + s * 0.5 * d.normal
                r, c = np.floor((p - st.origin_m) / res).astype(int)[::-1]
                if 0 <= r < h and 0 <= c < w:
                    anchors.append((r, c))
        self.anchors = np.array(anchors, dtype=np.int64).reshape(-1, 2)
        self.groups = self._anchor_groups(self._passage_labels())
        self.body_groups = self._anchor_groups(self._body_labels())
        self.pocket_base = self._pocket_area()

    def _free(self) -> np.ndarray:
        return (self.sem == FLOOR) | (self.sem == CATEGORY_IDS["door"])

    def _passage_labels(self) -> np.ndarray:
        passage = clearance_cells(self._free()) * RESOLUTION_M >= PASSAGE_WIDTH_M / 2 - 1e-6
        _, lab = cv2.connectedComponents(passage.astype(np.uint8), connectivity=8)
        return lab

    def _body_labels(self) -> np.ndarray:
        body = clearance_cells(self._free()) * RESOLUTION_M >= BODY_RADIUS_M + 0.036
        _, lab = cv2.connectedComponents(body.astype(np.uint8), connectivity=8)
        return lab

    def _anchor_groups(self, lab: np.ndarray) -> list[set[int]]:
        if not len(self.anchors):
            return []
        ids = lab[self.anchors[:, 0], self.anchors[:, 1]]
        groups: dict[int, set[int]] = {}
        for k, v in enumerate(ids):
            if v:
                groups.setdefault(int(v), set()).add(k)
        return list(groups.values())

    def _pocket_area(self) -> float:
        """Walkable floor (body clearance) not connected to any doorway anchor, in m^2."""
        body = clearance_cells(self._free()) * RESOLUTION_M >= BODY_RADIUS_M + 0.036
        _, lab = cv2.connectedComponents(body.astype(np.uint8), connectivity=8)
        if len(self.anchors):
            main = np.unique(lab[self.anchors[:, 0], self.anchors[:, 1]])
            main = main[main > 0]
        else:
            counts = np.bincount(lab.ravel())
            counts[0] = 0
            main = np.array([counts.argmax()])
        pocket = body & ~np.isin(lab, main)
        return float(pocket.sum()) * RESOLUTION_M**2

    def connectivity_ok(self) -> bool:
        for lab, groups in (
            (self._passage_labels(), self.groups),
            (self._body_labels(), self.body_groups),
        ):
            ids = lab[self.anchors[:, 0], self.anchors[:, 1]] if len(self.anchors) else np.zeros(0)
            for g in groups:
                vals = {int(ids[k]) for k in g}
                if len(vals) != 1 or 0 in vals:
                    return False
        return self._pocket_area() <= self.pocket_base + 0.25

    def place(self, room: int, t: str, room_type: str) -> np.ndarray | None:
        """Try to place one object of type ``t`` in ``room``; returns its cells' mask or None."""
        assets = assets_by_type()[t]
        cat = CATEGORY_IDS[PROCTHOR_TYPES.get(t, "other")]
        room_cells = self.st.rooms == room
        for _ in range(ATTEMPTS_PER_OBJECT):
            _, sx, _, sz = assets[int(self.rng.integers(len(assets)))]
            anchor = _anchors_allowed(t)[int(self.rng.integers(len(_anchors_allowed(t))))]
            cells = self._sample_rect(room_cells, sx, sz, anchor)
            if cells is None:
                continue
            r0, c0, hh, ww = cells
            before = self.sem[r0 : r0 + hh, c0 : c0 + ww].copy()
            self.sem[r0 : r0 + hh, c0 : c0 + ww] = cat
            if self.connectivity_ok():
                mask = np.zeros(self.sem.shape, dtype=bool)
                mask[r0 : r0 + hh, c0 : c0 + ww] = True
                return mask
            self.sem[r0 : r0 + hh, c0 : c0 + ww] = before
        return None

    def _sample_rect(self, room_cells, sx, sz, anchor) -> tuple[int, int, int, int] | None:
        res = RESOLUTION_M
        # Back-to-wall direction: 0 = wall below (-y), 1 = above, 2 = left (-x), 3 = right.
        direction = int(self.rng.integers(4))
        width, depth = sx, sz
        if direction < 2:
            hh, ww = round(depth / res), round(width / res)
        else:
            hh, ww = round(width / res), round(depth / res)
        hh, ww = max(hh, 2), max(ww, 2)
        blocked = ~(room_cells & (self.sem == FLOOR)) | self.reserved
        H, W = blocked.shape
        if hh + 2 >= H or ww + 2 >= W:
            return None
        ib = cv2.integral(blocked.astype(np.uint8))
        ok = _box_sum(ib, hh, ww) == 0  # (H - hh + 1, W - ww + 1), top-left = (row, col)
        wall = cv2.integral((self.sem == WALL).astype(np.uint8))
        need_back = 0.8
        if anchor in ("onEdge", "inCorner"):
            # Sum of wall cells in the 1-cell strip behind the back edge.
            if direction == 0:
                strip = _box_sum(wall, 1, ww)[: H - hh + 1 - 1, : W - ww + 1]
                back = np.zeros_like(ok)
                back[1:, :] = strip >= need_back * ww
            elif direction == 1:
                strip = _box_sum(wall, 1, ww)[hh:, : W - ww + 1]
                back = np.zeros_like(ok)
                back[: strip.shape[0], :] = strip >= need_back * ww
            elif direction == 2:
                strip = _box_sum(wall, hh, 1)[: H - hh + 1, : W - ww]
                back = np.zeros_like(ok)
                back[:, 1:] = strip >= need_back * hh
            else:
                strip = _box_sum(wall, hh, 1)[: H - hh + 1, ww:]
                back = np.zeros_like(ok)
                back[:, : strip.shape[1]] = strip >= need_back * hh
            ok &= back
            if anchor == "inCorner":
                if direction < 2:
                    side = _box_sum(wall, hh, 1)
                    left = np.zeros_like(ok)
                    left[:, 1:] = side[: H - hh + 1, : W - ww] >= need_back * hh
                    right = np.zeros_like(ok)
                    right[:, : W - ww] = side[: H - hh + 1, ww:] >= need_back * hh
                else:
                    side = _box_sum(wall, 1, ww)
                    left = np.zeros_like(ok)
                    left[1:, :] = side[: H - hh, : W - ww + 1] >= need_back * ww
                    right = np.zeros_like(ok)
                    right[: H - hh, :] = side[hh:, : W - ww + 1] >= need_back * ww
                ok &= left | right
        else:
            m = round(MIDDLE_CLEARANCE_M / res)
            occupied = (self.sem != FLOOR) & (self.sem != CATEGORY_IDS["door"])
            io = cv2.integral(np.pad(occupied, m, constant_values=1).astype(np.uint8))
            ok &= _box_sum(io, hh + 2 * m, ww + 2 * m) == 0
        idx = np.flatnonzero(ok)
        if not idx.size:
            return None
        k = int(idx[int(self.rng.integers(idx.size))])
        r0, c0 = divmod(k, ok.shape[1])
        return r0, c0, hh, ww

    def chairs_around(self, table: np.ndarray, room: int) -> int:
        """Put up to two chairs on each long side of a placed table; returns how many."""
        rows, cols = np.nonzero(table)
        r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
        _, sx, _, sz = assets_by_type()["Chair"][
            int(self.rng.integers(len(assets_by_type()["Chair"])))
        ]
        size = round(min(sx, sz) / RESOLUTION_M)
        horizontal = (c1 - c0) >= (r1 - r0)
        length = (c1 - c0) if horizontal else (r1 - r0)
        n = int(min(2, max(1, length // (size + 4))))
        offsets = [round((k + 0.5) * length / n - size / 2) for k in range(n)]
        placed = 0
        room_cells = self.st.rooms == room
        for side in (0, 1):
            for off in offsets:
                if horizontal:
                    rr0 = r0 - size if side == 0 else r1
                    cc0 = c0 + off
                else:
                    rr0 = r0 + off
                    cc0 = c0 - size if side == 0 else c1
                if (
                    rr0 < 0
                    or cc0 < 0
                    or rr0 + size > self.sem.shape[0]
                    or cc0 + size > self.sem.shape[1]
                ):
                    continue
                sl = (slice(rr0, rr0 + size), slice(cc0, cc0 + size))
                if not ((self.sem[sl] == FLOOR) & room_cells[sl] & ~self.reserved[sl]).all():
                    continue
                self.sem[sl] = CATEGORY_IDS["chair"]
                if self.connectivity_ok():
                    placed += 1
                else:
                    self.sem[sl] = FLOOR
        return placed


def furnish_plan(st: PlanStructure, rng: np.random.Generator) -> tuple[np.ndarray, list[str]]:
    """Furnish an R2V plan structure by rule (module docstring).

    Args:
        st: the unfurnished plan.
        rng: the furnishing generator (the loader seeds it from the layout name).

    Returns:
        The furnished semantic grid and the placed object types (in order).
    """
    planner = _Planner(st, rng)
    placed: list[str] = []
    res2 = RESOLUTION_M**2
    for room, types in enumerate(st.room_types):
        parts = [t for t in types.split("+") if t in MAX_COVERAGE]
        if not parts:
            continue
        area = float((st.rooms == room).sum()) * res2
        if area < 3.0:
            continue
        budget = max(MAX_COVERAGE[t] for t in parts) * area
        covered = 0.0
        queue = [t for p in parts for t in ANCHORS[p]]
        pool: dict[str, float] = {}
        for p in parts:
            for t, wgt in _candidate_types(p):
                pool[t] = max(pool.get(t, 0.0), wgt)
        names = sorted(pool)
        weights = np.array([pool[t] for t in names])
        n_obj = 0
        fails = 0
        while n_obj < MAX_OBJECTS_PER_ROOM and fails < 4 and covered < budget:
            if queue:
                t = queue.pop(0)
            else:
                t = names[int(rng.choice(len(names), p=weights / weights.sum()))]
            ann = placement_annotations()
            if not ann["multiplePerRoom"].get(t) and t in placed[len(placed) - n_obj :]:
                fails += 1
                continue
            mask = planner.place(room, t, parts[0])
            if mask is None:
                fails += 1
                continue
            area_t = float(mask.sum()) * res2
            covered += area_t
            placed.append(t)
            n_obj += 1
            if t == "DiningTable":
                k = planner.chairs_around(mask, room)
                placed.extend(["Chair"] * k)
                n_obj += k
    return planner.sem, placed
