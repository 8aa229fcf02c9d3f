"""The semantic category table (paper section 3: a one-hot C x H x W map; C = 16 here).

Id 0 is free floor. Traversable categories are floor and door; everything else is an obstacle.
The exterior of a building and cells outside a map are ``wall`` (agents live inside).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Category:
    """One semantic channel.

    Attributes:
        id: channel index and cell value in ``Layout.semantic``.
        name: short name.
        colour: RGB 0-255 used by the renderer.
        traversable: agents may stand on it.
        description: what maps to it.
    """

    id: int
    name: str
    colour: tuple[int, int, int]
    traversable: bool
    description: str


CATEGORIES: tuple[Category, ...] = (
    Category(0, "floor", (235, 235, 228), True, "free floor of any room, entrance areas"),
    Category(1, "wall", (40, 40, 40), False, "walls, railings, the exterior, outside the map"),
    Category(2, "door", (250, 210, 120), True, "door openings (traversable, kept free)"),
    Category(3, "bed", (70, 130, 180), False, "Bed, DogBed"),
    Category(4, "sofa", (200, 80, 80), False, "Sofa, ArmChair, Ottoman"),
    Category(5, "chair", (230, 150, 60), False, "Chair, Stool"),
    Category(6, "table", (140, 90, 50), False, "DiningTable, CoffeeTable, SideTable, Desk"),
    Category(
        7, "cabinet", (120, 160, 90), False, "Dresser, ShelvingUnit, TVStand, Safe, Box, closets"
    ),
    Category(8, "counter", (150, 110, 170), False, "CounterTop, R2V cooking_counter"),
    Category(9, "appliance", (90, 190, 190), False, "Fridge, WashingMachine, ClothesDryer"),
    Category(10, "sink", (100, 150, 230), False, "Sink, R2V washing_basin"),
    Category(11, "toilet", (180, 180, 240), False, "Toilet, R2V toilet"),
    Category(12, "bathtub", (60, 90, 160), False, "R2V bathtub, shower"),
    Category(13, "plant", (60, 160, 60), False, "HousePlant"),
    Category(14, "tv", (30, 30, 120), False, "Television standing on furniture"),
    Category(15, "other", (160, 160, 160), False, "other floor objects, R2V special, stairs"),
)
"""The category table; ``CATEGORIES[i].id == i``."""

NUM_CATEGORIES: int = len(CATEGORIES)
CATEGORY_IDS: dict[str, int] = {c.name: c.id for c in CATEGORIES}
FLOOR: int = CATEGORY_IDS["floor"]
WALL: int = CATEGORY_IDS["wall"]
DOOR: int = CATEGORY_IDS["door"]
TRAVERSABLE: np.ndarray = np.array([c.traversable for c in CATEGORIES], dtype=bool)
"""``TRAVERSABLE[id]`` is True for floor and door."""
COLOURS: np.ndarray = np.array([c.colour for c in CATEGORIES], dtype=np.uint8)

PROCTHOR_TYPES: dict[str, str] = {
    "Bed": "bed",
    "DogBed": "bed",
    "Sofa": "sofa",
    "ArmChair": "sofa",
    "Ottoman": "sofa",
    "Footstool": "sofa",
    "Chair": "chair",
    "Stool": "chair",
    "DiningTable": "table",
    "CoffeeTable": "table",
    "SideTable": "table",
    "Desk": "table",
    "Dresser": "cabinet",
    "ShelvingUnit": "cabinet",
    "TVStand": "cabinet",
    "Safe": "cabinet",
    "Box": "cabinet",
    "LaundryHamper": "cabinet",
    "CounterTop": "counter",
    "Fridge": "appliance",
    "WashingMachine": "appliance",
    "ClothesDryer": "appliance",
    "Sink": "sink",
    "Toilet": "toilet",
    "ShowerCurtain": "bathtub",
    "HousePlant": "plant",
    "Television": "tv",
}
"""ProcTHOR ``objectType`` -> category name; unlisted floor objects are ``other``."""

R2V_ICONS: dict[str, str] = {
    "bathtub": "bathtub",
    "cooking_counter": "counter",
    "toilet": "toilet",
    "washing_basin": "sink",
    "special": "other",
    "stairs": "other",
}
"""R2V icon -> category name (``entrance`` is floor: the genkan is walkable)."""

ALIASES: dict[str, str] = {
    # PONI (MP3D) and SemExp (Gibson) names, so user maps can name their channels.
    "out-of-bounds": "wall",
    "unknown": "wall",
    "obstacle": "other",
    "free": "floor",
    "floor": "floor",
    "wall": "wall",
    "door": "door",
    "chair": "chair",
    "stool": "chair",
    "table": "table",
    "dining-table": "table",
    "dining_table": "table",
    "picture": "wall",
    "cabinet": "cabinet",
    "chest_of_drawers": "cabinet",
    "clothes": "cabinet",
    "shelf": "cabinet",
    "cushion": "sofa",
    "sofa": "sofa",
    "couch": "sofa",
    "seating": "sofa",
    "bed": "bed",
    "plant": "plant",
    "potted plant": "plant",
    "potted_plant": "plant",
    "sink": "sink",
    "toilet": "toilet",
    "towel": "other",
    "tv": "tv",
    "tv_monitor": "tv",
    "shower": "bathtub",
    "bathtub": "bathtub",
    "counter": "counter",
    "oven": "counter",
    "refrigerator": "appliance",
    "appliance": "appliance",
    "fireplace": "other",
    "gym_equipment": "other",
    "book": "other",
    "clock": "other",
    "vase": "other",
    "cup": "other",
    "bottle": "other",
    "other": "other",
}
"""Category names used by PONI (MP3D) and SemExp (Gibson) maps -> ours."""


def category_id(name: str) -> int:
    """Our category id for one of our names, a ProcTHOR type, an R2V icon or a PONI/SemExp name.

    Raises:
        ValueError: for an unknown name, listing the accepted ones.
    """
    if name in CATEGORY_IDS:
        return CATEGORY_IDS[name]
    for table in (PROCTHOR_TYPES, R2V_ICONS, ALIASES):
        if name in table:
            return CATEGORY_IDS[table[name]]
        if name.lower() in table:
            return CATEGORY_IDS[table[name.lower()]]
    raise ValueError(
        f"unknown category name {name!r}; expected one of {sorted(CATEGORY_IDS)} or an alias "
        f"among {sorted(ALIASES)}"
    )
