"""Furnished domestic layouts (paper sections 3, 4.2): sources -> ``Layout``, spatial queries and
robot views. Imports only ``heronav.geometry`` (and numpy, OpenCV, scikit-image, shapely; PyYAML
for the sidecars of user layouts).
"""

from heronav.layouts.attractors import Attractors, attractors, sample_pedestrian_goal
from heronav.layouts.categories import (
    CATEGORIES,
    DOOR,
    FLOOR,
    NUM_CATEGORIES,
    WALL,
    Category,
    category_id,
)
from heronav.layouts.layout import RESOLUTION_M, Layout, build_layout
from heronav.layouts.procthor import load_procthor, load_procthor_file
from heronav.layouts.r2v import load_r2v, load_r2v_file
from heronav.layouts.registry import (
    layout_names,
    load_layout,
    split_of,
    splits,
    user_layout_names,
)
from heronav.layouts.routing import (
    UnreachableError,
    geodesic_distance_field,
    geodesic_path,
    geodesic_paths,
    goal_distance_field,
    path_length,
)
from heronav.layouts.sampling import sample_free_points, sample_start_goal
from heronav.layouts.semantic_maps import load_semantic_map, semantic_to_layout
from heronav.layouts.views import CumulativeMap, local_map

__all__ = [
    "CATEGORIES",
    "DOOR",
    "FLOOR",
    "NUM_CATEGORIES",
    "RESOLUTION_M",
    "WALL",
    "Attractors",
    "Category",
    "CumulativeMap",
    "Layout",
    "UnreachableError",
    "attractors",
    "build_layout",
    "category_id",
    "geodesic_distance_field",
    "geodesic_path",
    "geodesic_paths",
    "goal_distance_field",
    "layout_names",
    "load_layout",
    "load_procthor",
    "load_procthor_file",
    "load_r2v",
    "load_r2v_file",
    "load_semantic_map",
    "local_map",
    "path_length",
    "sample_free_points",
    "sample_pedestrian_goal",
    "sample_start_goal",
    "semantic_to_layout",
    "split_of",
    "splits",
    "user_layout_names",
]
