"""Validation against RVO2: seeded random ORCA cases, conditioning probes, agreement report.

RVO2 computes in float32, this package in float64. Agreement is therefore defined on
float32-exact inputs and on *well-conditioned* agents: those whose velocity does not move under
ulp-sized input changes (:func:`sensitivity`) and whose LP optimum is not degenerate
(:func:`degenerate_optimum`). Used by the test suite and by ``benchmarks/crowd_agreement.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely

from heronav.crowd.obstacles import ObstacleSet
from heronav.crowd.orca import orca_velocities
from heronav.crowd.params import OrcaParams
from heronav.crowd.scenarios import l_shape, rectangle, room, u_shape

KINDS = ("open", "rectangles", "l_u_shapes", "room")


def f32(a) -> np.ndarray:
    """Round to float32 and back: inputs both implementations represent exactly."""
    return np.asarray(a, dtype=np.float64).astype(np.float32).astype(np.float64)


def obstacle_map(kind: str, rng: np.random.Generator) -> tuple[list[np.ndarray], object]:
    """Polygons of a case and the region agents may start in (a shapely geometry)."""
    if kind == "open":
        return [], shapely.box(-3, -3, 3, 3)
    if kind == "rectangles":
        polys = [
            rectangle(
                rng.uniform(-3, 3, 2),
                rng.uniform(0.4, 1.5),
                rng.uniform(0.3, 1.0),
                rng.uniform(0, np.pi),
            )
            for _ in range(rng.integers(1, 6))
        ]
        region = shapely.box(-4, -4, 4, 4)
    elif kind == "l_u_shapes":
        polys = []
        for _ in range(rng.integers(1, 4)):
            make = l_shape if rng.random() < 0.5 else u_shape
            polys.append(
                make(
                    rng.uniform(-3, 3, 2),
                    rng.uniform(1.0, 2.0),
                    rng.uniform(0.3, 0.5),
                    rng.uniform(0, 2 * np.pi),
                )
            )
        region = shapely.box(-4, -4, 4, 4)
    elif kind == "room":
        w, h = rng.uniform(5, 9), rng.uniform(4, 7)
        inner = rng.uniform(-0.4, 0.4) * w
        polys = [
            room(w, h),  # enclosing wall, clockwise
            np.array([[inner, -h / 2], [inner, rng.uniform(-0.2, 0.3) * h]]),  # wall from it
            np.array(
                [
                    rng.uniform(-w / 2 + 0.5, 0, 2) * [1, 0] + [0, h / 4],
                    rng.uniform(0.2, w / 2 - 0.5, 2) * [1, 0] + [0, h / 4],
                ]
            )[:, :2],  # free wall
            rectangle(rng.uniform(-1.5, 1.5, 2), 1.0, 0.6, rng.uniform(0, np.pi)),
        ]
        region = shapely.box(-w / 2, -h / 2, w / 2, h / 2)
    else:
        raise ValueError(kind)
    return [f32(p) for p in polys], region


def random_case(kind: str, seed: int):
    """One seeded one-step case: (positions, velocities, prefs, radii, max_speeds, polygons)."""
    rng = np.random.default_rng([seed, KINDS.index(kind)])
    polys, region = obstacle_map(kind, rng)
    solids = [shapely.Polygon(p) for p in polys if len(p) > 2 and kind != "room"]
    if kind == "room":
        solids = [shapely.Polygon(polys[3])]
    n = int(rng.integers(2, 25))
    minx, miny, maxx, maxy = region.bounds
    pos = []
    while len(pos) < n:
        p = rng.uniform([minx, miny], [maxx, maxy])
        pt = shapely.Point(p)
        if region.contains(pt) and not any(s.contains(pt) for s in solids):
            pos.append(p)
    pos = f32(np.array(pos))
    ang = rng.uniform(0, 2 * np.pi, (2, n))
    speed = rng.uniform(0, 1, (2, n))
    vel = f32(np.stack([np.cos(ang[0]), np.sin(ang[0])], 1) * speed[0, :, None])
    pref = f32(np.stack([np.cos(ang[1]), np.sin(ang[1])], 1) * 1.3 * speed[1, :, None])
    radii = f32(rng.choice([0.3, 0.3, 0.25, 0.35], n))
    vmax = f32(rng.choice([1.0, 1.0, 0.8, 1.2], n))
    return pos, vel, pref, radii, vmax, polys


def sensitivity(pos, vel, pref, radii, vmax, obstacles, params, *, trials: int = 6):
    """Per agent, how far our result moves when the inputs move by float32 rounding (~2 ulp).

    An agent whose result moves by more than the agreement tolerance sits on a knife edge
    (degenerate LP optimum, near-parallel constraints, a branch boundary): there float32 and
    float64 legitimately disagree, and such agents are not 'well-conditioned'.
    """
    base = orca_velocities(pos, vel, pref, radii, vmax, obstacles, params)
    worst = np.zeros(len(pos))
    for k in range(trials):
        rng = np.random.default_rng(10_000 + k)

        def jiggle(a, rng=rng):
            return a * (1 + rng.uniform(-2.4e-7, 2.4e-7, np.shape(a)))

        moved = orca_velocities(
            jiggle(pos), jiggle(vel), jiggle(pref), radii, vmax, obstacles, params
        )
        worst = np.maximum(worst, np.abs(moved - base).max(axis=1))
    return base, worst


def degenerate_optimum(
    lines: np.ndarray, x: np.ndarray, vmax: float, *, tol: float = 1e-4, min_det: float = 0.15
) -> bool:
    """Whether ``x`` sits at a degenerate or ill-conditioned optimum of the ORCA program.

    ``lines`` are ``(L, 4)`` rows ``qx, qy, dx, dy``. Where ``x`` satisfies every line, the
    active set is the lines (and the speed circle) through ``x``: three or more at one point (as
    when several obstacle legs meet at the velocity-obstacle apex ``v = 0``), or two at an angle
    with ``|det| < min_det``, make the optimum a float32 knife edge. Where no point satisfies
    every line (LP3), the lines of largest violation decide it too: a near-parallel pair among
    them is ill-conditioned.
    """
    if len(lines) == 0:
        return False
    q, d = lines[:, :2], lines[:, 2:]
    viol = d[:, 0] * (q[:, 1] - x[1]) - d[:, 1] * (q[:, 0] - x[0])
    dirs = []
    worst = viol.max()
    if worst > tol:
        dirs += list(d[viol >= worst - tol])
    dirs += list(d[np.abs(viol) <= tol])
    speed = float(np.hypot(*x))
    if abs(speed - vmax) <= tol and speed > 0:
        dirs.append(np.array([-x[1], x[0]]) / speed)
    n_active = int(np.sum(np.abs(viol) <= tol)) + (abs(speed - vmax) <= tol and speed > 0)
    if n_active >= 3:
        return True
    for a in range(len(dirs)):
        for b in range(a + 1, len(dirs)):
            if abs(dirs[a][0] * dirs[b][1] - dirs[a][1] * dirs[b][0]) < min_det:
                return True
    return False


@dataclass
class AgreementReport:
    """Counts of one agreement run (one case kind)."""

    kind: str
    cases: int
    agents: int
    well_conditioned: int
    mismatched: list = field(default_factory=list)
    """``(seed, agent, error)`` of well-conditioned agents off by more than the tolerance."""
    max_error_well: float = 0.0
    within_tol_all: int = 0
    """Agents (conditioned or not) within the tolerance."""


def agreement(
    kind: str, seeds, params: OrcaParams, *, tol: float = 1e-5, sens_tol: float = 3e-6
) -> AgreementReport:
    """Compare one-step velocities with RVO2 (pyrvo) on the seeded cases of ``kind``."""
    from heronav.crowd.reference import rvo2_velocities

    rep = AgreementReport(kind, 0, 0, 0)
    for seed in seeds:
        pos, vel, pref, radii, vmax, polys = random_case(kind, seed)
        ours, sens = sensitivity(
            pos, vel, pref, radii, vmax, ObstacleSet.from_polygons(polys), params
        )
        ref, lines = rvo2_velocities(pos, vel, pref, radii, vmax, polys, params, with_lines=True)
        err = np.abs(ours - ref).max(axis=1)
        deg = np.array(
            [
                degenerate_optimum(lines[i], ours[i], vmax[i])
                or degenerate_optimum(lines[i], ref[i], vmax[i])
                for i in range(len(pos))
            ]
        )
        ok = (sens <= sens_tol) & ~deg
        rep.cases += 1
        rep.agents += len(pos)
        rep.well_conditioned += int(ok.sum())
        rep.within_tol_all += int((err <= tol).sum())
        if ok.any():
            rep.max_error_well = max(rep.max_error_well, float(err[ok].max()))
        rep.mismatched += [(seed, int(i), float(err[i])) for i in np.nonzero(ok & (err > tol))[0]]
    return rep
