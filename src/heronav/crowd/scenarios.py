"""Standard crowd scenarios and obstacle maps, shared by tests, benchmarks and the simulator."""

from __future__ import annotations

import numpy as np


def circle_crossing(
    n: int, rng: np.random.Generator, *, radius_m: float | None = None, jitter: float = 0.15
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` agents on a circle with jittered angles, goals at the antipodes.

    The radius defaults to ``max(4, n / (2 pi))`` m (about 1 m of arc per agent); angles are
    equally spaced with a uniform jitter of ``jitter`` times the spacing and +-0.1 m radially.
    Returns ``(starts, goals)``, each ``(n, 2)``.
    """
    radius = max(4.0, n / (2 * np.pi)) if radius_m is None else float(radius_m)
    spacing = 2 * np.pi / n
    ang = np.arange(n) * spacing + rng.uniform(-jitter, jitter, n) * spacing
    rad = radius + rng.uniform(-0.1, 0.1, n)
    starts = np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
    return starts, -starts


def pref_toward(goals: np.ndarray, positions: np.ndarray, speed: float | np.ndarray = 1.0):
    """Preferred velocity toward the goal, normalised to ``speed`` when farther than that
    (CrowdNav's rule: ``v_pref = g - p`` scaled down to ``speed`` when longer)."""
    d = goals - positions
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    speed = np.asarray(speed, dtype=np.float64)[..., None] if np.ndim(speed) else speed
    scale = np.where(dist > speed, speed / np.maximum(dist, 1e-12), 1.0)
    return d * scale


def rectangle(center, width: float, height: float, angle: float) -> np.ndarray:
    """A counter-clockwise (solid) rectangle."""
    hw, hh = width / 2, height / 2
    corners = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
    c, s = np.cos(angle), np.sin(angle)
    return corners @ np.array([[c, s], [-s, c]]) + np.asarray(center, dtype=np.float64)


def _transform(poly: np.ndarray, center, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return poly @ np.array([[c, s], [-s, c]]) + np.asarray(center, dtype=np.float64)


def l_shape(center, size: float, thickness: float, angle: float) -> np.ndarray:
    """A counter-clockwise L (non-convex: one reflex vertex)."""
    a, t = size, thickness
    poly = np.array([[0, 0], [a, 0], [a, t], [t, t], [t, a], [0, a]]) - a / 3
    return _transform(poly, center, angle)


def u_shape(center, size: float, thickness: float, angle: float) -> np.ndarray:
    """A counter-clockwise U (non-convex: two reflex vertices)."""
    a, t = size, thickness
    poly = (
        np.array(
            [[0, 0], [a, 0], [a, a], [a - t, a], [a - t, t], [t, t], [t, a], [0, a]],
            dtype=np.float64,
        )
        - a / 2
    )
    return _transform(poly, center, angle)


def ring_of_rectangles(radius: float, *, count: int = 10) -> list[np.ndarray]:
    """Ten rotated 1.0 x 0.6 m rectangles (40 segments): six on a ring at 0.55 R and four around
    the centre at (+-0.22 R, +-0.22 R), the throughput benchmark's obstacle map."""
    polys = []
    for k in range(6):
        a = 2 * np.pi * k / 6 + np.pi / 6
        polys.append(rectangle((0.55 * radius * np.cos(a), 0.55 * radius * np.sin(a)), 1.0, 0.6, a))
    for k, (sx, sy) in enumerate([(1, 1), (-1, 1), (-1, -1), (1, -1)]):
        polys.append(rectangle((0.22 * radius * sx, 0.22 * radius * sy), 1.0, 0.6, 0.4 + k))
    return polys[:count]


def room(width: float, height: float) -> np.ndarray:
    """An enclosing rectangular wall, clockwise (agents inside), centred at the origin."""
    hw, hh = width / 2, height / 2
    return np.array([[-hw, -hh], [-hw, hh], [hw, hh], [hw, -hh]])
