"""Pure geometry: polygons, grids, rasterisation and contour -> polygon conversion.

Everything here is a pure function of numpy arrays, in the world frame of ``DESIGN.md`` (x right,
y up, metres; grid cell ``[row, col]`` covers ``origin + (col, row) * resolution``).
"""

from heronav.geometry.contours import mask_to_polygons
from heronav.geometry.grids import (
    cell_centres,
    clearance_cells,
    segment_is_clear,
    world_to_cell,
)
from heronav.geometry.polygons import (
    clean_ring,
    is_simple,
    orient,
    point_segment_distance,
    points_in_polygon,
    polygon_edges,
    signed_area,
)
from heronav.geometry.raster import rasterise_polygon, rasterise_polygons, segment_band

__all__ = [
    "cell_centres",
    "clean_ring",
    "clearance_cells",
    "is_simple",
    "mask_to_polygons",
    "orient",
    "point_segment_distance",
    "points_in_polygon",
    "polygon_edges",
    "rasterise_polygon",
    "rasterise_polygons",
    "segment_band",
    "segment_is_clear",
    "signed_area",
    "world_to_cell",
]
