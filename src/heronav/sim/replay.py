"""Recorded crowds replayed: the ``dataset`` scenario (paper section 6.4, Table 3 and Table 2's
"-dataset" rows; DESIGN.md "Benchmark protocol").

The ETH/UCY recordings shipped for the predictor (the files and their leave-one-scene-out
splits of :mod:`heronav.predict.eth_ucy`) are the crowd, in open space:

* **Resampling.** A recording is annotated every 0.4 s (10 frame ids, the benchmark's
  convention); its tracks are resampled at the env's step by linear interpolation between a
  pedestrian's annotated frames (:func:`resample`). Times are counted in integer units common
  to both steps (0.05 s for 0.4 s and 0.25 s), so at the times the two grids share a position
  is the annotation itself. A pedestrian is present from its first to its last annotated
  frame, at the env steps within that span.
* **Invisible robot.** Pedestrians follow the recording whatever the robot does; their
  velocities are the finite differences of the resampled track (zero at its first step), so
  that the observed velocities and histories agree. A pedestrian's history before its first
  step repeats its first position, as every pedestrian's history at an episode start in the
  other settings.
* **Episodes** (:meth:`Replay.reset_env`, every draw from the env's generator): the scene (the
  simulator's pool index; drawn when not given), a start step uniform over the windows of
  ``max_steps`` steps of the scene's recordings that hold at least :data:`MIN_PEDESTRIANS`
  pedestrians, then the robot's start and goal uniform in the crowd's movement range (the
  bounding box of the window's pedestrian positions shrunk by ``replay_margin_m``), their
  distance within ``[min_geodesic_m, max_geodesic_m]``, the start clear of every pedestrian
  at the first step and the goal at the first and the last step of the window (surface gap
  ``replay_gap_m``). Of the pedestrians present in the window at most ``n_humans`` are kept:
  those that come nearest to the start-goal segment during it.

The state holds each episode's tracks, so that copies of it step alike wherever they go (the
lookahead, :func:`heronav.sim.world.pedestrian_futures`): in the ``dataset`` scenario
``ped_wp[e, i, k]`` is pedestrian ``i``'s position at step ``k`` of the episode (NaN where it
is absent), ``ped_wp_n[e, i]`` the number of steps held (``max_steps + 1`` and
:data:`LOOKAHEAD_STEPS` beyond, for lookaheads; 0 for an empty slot) and ``ped_goal`` its last
position held. Rules and reasons: docs/decisions.md "Dataset episodes".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

import numpy as np
from numba import njit

from heronav.sim.config import EnvConfig
from heronav.sim.state import WorldState

SCENES: tuple[str, ...] = ("eth", "hotel", "univ", "zara1", "zara2")
"""The five ETH/UCY scenes (:data:`heronav.predict.eth_ucy.SCENES`), in the pool's order."""
SOURCE_DT_S = 0.4
"""Time between two annotated frames (:data:`heronav.predict.eth_ucy.DT_S`)."""
LOOKAHEAD_STEPS = 20
"""Steps of the recording held beyond ``max_steps`` (lookaheads past the step limit)."""
MIN_PEDESTRIANS = 2
"""A window holds at least this many pedestrians (the robot is to meet a crowd)."""
PAIR_DRAWS = 100
"""Start-goal pairs drawn in one window before another window is drawn."""
MAX_WINDOW_DRAWS = 1000
"""Windows drawn before :meth:`Replay.reset_env` gives up (``RuntimeError``)."""


@dataclass(frozen=True)
class Tracks:
    """One recording resampled at the env step.

    Attributes:
        name: the file's name (e.g. ``biwi_eth.txt``).
        pos: ``(T, P, 2)`` positions at steps ``0 .. T - 1`` (step 0 at the first annotated
            frame), NaN where a pedestrian is absent.
        first, last: ``(P,)`` the first and last step of each pedestrian (``last < first``:
            never at a step).
        ped_ids: ``(P,)`` the recording's pedestrian ids.
        frame0: the first annotated frame id; ``frame_step``: frame ids per annotation step.
        units: ``(a, b)``, the annotation step and the env step in integer time units.
    """

    name: str
    pos: np.ndarray
    first: np.ndarray
    last: np.ndarray
    ped_ids: np.ndarray
    frame0: float
    frame_step: float
    units: tuple[int, int]

    def step_of_frame(self, frame: float) -> float:
        """The (possibly fractional) env step at annotated frame id ``frame``."""
        a, b = self.units
        return (frame - self.frame0) / self.frame_step * a / b


def time_units(dt_s: float, source_dt_s: float = SOURCE_DT_S) -> tuple[int, int]:
    """``(a, b)``: the annotation step and the env step as integer multiples of their largest
    common unit (0.4 s and 0.25 s: 8 and 5 units of 0.05 s)."""
    src = Fraction(str(source_dt_s)).limit_denominator(1_000_000)
    env = Fraction(str(dt_s)).limit_denominator(1_000_000)
    num = math.gcd(src.numerator, env.numerator)
    unit = Fraction(num, math.lcm(src.denominator, env.denominator))
    return int(src / unit), int(env / unit)


def resample(
    ann: np.ndarray, dt_s: float, *, source_dt_s: float = SOURCE_DT_S, name: str = ""
) -> Tracks:
    """The tracks of a ``frame ped x y`` recording ``[L, 4]`` resampled every ``dt_s``.

    Annotation ``j`` (frame ``frame0 + j frame_step``, ``frame_step`` the frame ids' largest
    common step) is at ``j a`` units, env step ``n`` at ``n b`` (:func:`time_units`); a
    pedestrian annotated at ``j_0 < ... < j_m`` is present at the steps ``n`` with
    ``j_0 a <= n b <= j_m a``, at the linear interpolation (``np.interp``, exact at the
    annotated times) of its annotated positions.
    """
    frames = ann[:, 0]
    uniq = np.unique(frames)
    steps = np.diff(uniq).astype(np.int64)
    frame_step = float(np.gcd.reduce(steps)) if steps.size else 1.0
    frame0 = float(uniq[0])
    j = np.rint((frames - frame0) / frame_step).astype(np.int64)
    a, b = time_units(dt_s, source_dt_s)
    n_steps = int(a * j.max()) // b + 1
    ped_ids, col = np.unique(ann[:, 1], return_inverse=True)
    n_ped = len(ped_ids)
    pos = np.full((n_steps, n_ped, 2), np.nan)
    first = np.zeros(n_ped, dtype=np.int64)
    last = np.full(n_ped, -1, dtype=np.int64)
    order = np.lexsort((j, col))
    bounds = np.searchsorted(col[order], np.arange(n_ped + 1))
    for p in range(n_ped):
        rows = order[bounds[p] : bounds[p + 1]]
        jj = j[rows]
        if np.any(np.diff(jj) <= 0):
            raise ValueError(f"{name}: pedestrian {ped_ids[p]:g} is annotated twice in a frame")
        lo = -(-int(a * jj[0]) // b)
        hi = int(a * jj[-1]) // b
        if hi < lo:
            continue
        x = (np.arange(lo, hi + 1) * b).astype(np.float64)
        xp = (jj * a).astype(np.float64)
        pos[lo : hi + 1, p, 0] = np.interp(x, xp, ann[rows, 2])
        pos[lo : hi + 1, p, 1] = np.interp(x, xp, ann[rows, 3])
        first[p], last[p] = lo, hi
    for arr in (pos, first, last, ped_ids):
        arr.flags.writeable = False
    return Tracks(name, pos, first, last, ped_ids, frame0, frame_step, (a, b))


@lru_cache(maxsize=64)
def load_tracks(scene: str, split: str, dt_s: float) -> tuple[Tracks, ...]:
    """The recordings of ``split`` of the leave-one-scene-out fold ``scene``
    (:func:`heronav.predict.eth_ucy.split_files`), resampled every ``dt_s`` (read once)."""
    from heronav.predict import eth_ucy

    folder = eth_ucy.data_dir()
    out = []
    for base in eth_ucy.split_files(scene, split):
        path = folder / (base + ".gz")
        ann = eth_ucy.read_annotations(path if path.exists() else folder / base)
        out.append(resample(ann, dt_s, source_dt_s=eth_ucy.DT_S, name=base))
    return tuple(out)


def window_counts(tracks: Tracks, window: int) -> np.ndarray:
    """``(T - window,)``: the number of pedestrians present at some step of the window of
    steps ``n0 .. n0 + window`` for every start ``n0`` whose window lies in the recording."""
    n_start = tracks.pos.shape[0] - window
    if n_start <= 0:
        return np.zeros(0, dtype=np.int64)
    diff = np.zeros(n_start + 1, dtype=np.int64)
    ok = tracks.last >= tracks.first
    lo = np.clip(tracks.first[ok] - window, 0, n_start)
    hi = np.clip(tracks.last[ok] + 1, 0, n_start)
    np.add.at(diff, lo, 1)
    np.add.at(diff, hi, -1)
    return np.cumsum(diff)[:n_start]


@dataclass(frozen=True)
class ReplayEpisode:
    """What :meth:`Replay.reset_env` drew for an episode (for rows, tests and figures)."""

    scene: str
    """The scene (leave-one-scene-out fold)."""
    recording: int
    """Index into :func:`load_tracks` of the scene and split."""
    name: str
    """The recording's file name."""
    start_step: int
    """The recording's step (at the env's ``dt_s``) of the episode's step 0."""
    start: np.ndarray
    """The robot's start ``(2,)``."""
    goal: np.ndarray
    """The robot's goal ``(2,)``."""
    columns: np.ndarray
    """``(n,)`` the recording's pedestrian columns in the env's slots ``0 .. n - 1``."""
    dropped: int
    """Pedestrians of the window left out by the ``n_humans`` cap."""


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances of the points ``p (..., 2)`` to the segment ``a b``."""
    d = b - a
    u = np.clip(((p - a) @ d) / max(float(d @ d), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + u[..., None] * d), axis=-1)


class Replay:
    """The scenes of a ``dataset`` config and the episodes drawn from their recordings.

    Args:
        cfg: an env config with ``scenario.kind == "dataset"``.
    """

    def __init__(self, cfg: EnvConfig) -> None:
        sc = cfg.scenario
        if sc.kind != "dataset":
            raise ValueError(f"Replay: scenario.kind is {sc.kind!r}, not 'dataset'")
        self.cfg = cfg
        self.scenes: tuple[str, ...] = SCENES if sc.scene == "all" else (sc.scene,)
        """The pool: episode ``k`` of an evaluation replays scene ``k mod len(scenes)``."""
        self.split = sc.split or "test"
        self.window = cfg.max_steps
        self._starts: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.episodes: dict[int, ReplayEpisode] = {}
        """Env index -> its current episode."""

    def tracks(self, scene: str) -> tuple[Tracks, ...]:
        """The recordings of ``scene``'s part (:func:`load_tracks`)."""
        return load_tracks(scene, self.split, float(self.cfg.dt_s))

    def starts(self, scene: str) -> tuple[np.ndarray, np.ndarray]:
        """``(recording, start step)`` of every window of ``scene`` that holds at least
        :data:`MIN_PEDESTRIANS` pedestrians (the start draw is uniform over them)."""
        if scene not in self._starts:
            recs, steps = [], []
            for r, tr in enumerate(self.tracks(scene)):
                (ok,) = np.nonzero(window_counts(tr, self.window) >= MIN_PEDESTRIANS)
                recs.append(np.full(len(ok), r, dtype=np.int64))
                steps.append(ok.astype(np.int64))
            self._starts[scene] = (np.concatenate(recs), np.concatenate(steps))
            if not len(self._starts[scene][0]):
                raise ValueError(
                    f"scene {scene!r} ({self.split}): no window of {self.window} steps holds "
                    f"{MIN_PEDESTRIANS} pedestrians"
                )
        return self._starts[scene]

    def scene_index(self, scene: int | str | None, rng: np.random.Generator) -> int:
        """The pool index of ``scene`` (name or index; None: drawn uniformly)."""
        if scene is None:
            return int(rng.integers(len(self.scenes)))
        if isinstance(scene, str):
            if scene not in self.scenes:
                raise ValueError(f"scene: {scene!r} is not in the pool {self.scenes}")
            return self.scenes.index(scene)
        si = int(scene)
        if not 0 <= si < len(self.scenes):
            raise ValueError(f"scene: index {si} outside the pool of {len(self.scenes)}")
        return si

    def draw(
        self, rng: np.random.Generator, scene: int | str | None = None, n_humans: int | None = None
    ) -> ReplayEpisode:
        """An episode (module docstring), drawn from ``rng`` only."""
        cfg = self.cfg
        sc = cfg.scenario
        name = self.scenes[self.scene_index(scene, rng)]
        recs, steps = self.starts(name)
        tracks = self.tracks(name)
        w = self.window
        lim = cfg.robot.radius_m + cfg.crowd.radius_m + sc.replay_gap_m
        cap = sc.n_humans if n_humans is None else int(n_humans)
        for _ in range(MAX_WINDOW_DRAWS):
            k = int(rng.integers(len(recs)))
            tr, n0 = tracks[recs[k]], int(steps[k])
            win = tr.pos[n0 : n0 + w + 1]
            (cols,) = np.nonzero((tr.first <= n0 + w) & (tr.last >= n0) & (tr.last >= tr.first))
            pts = win[:, cols].reshape(-1, 2)
            pts = pts[np.isfinite(pts[:, 0])]
            lo = pts.min(axis=0) + sc.replay_margin_m
            hi = pts.max(axis=0) - sc.replay_margin_m
            if np.any(hi < lo) or math.hypot(*(hi - lo)) < sc.min_geodesic_m:
                continue
            now = _present(win[0, cols])
            end = _present(win[-1, cols])
            for _ in range(PAIR_DRAWS):
                start = rng.uniform(lo, hi)
                goal = rng.uniform(lo, hi)
                if not sc.min_geodesic_m <= np.linalg.norm(goal - start) <= sc.max_geodesic_m:
                    continue
                if _near(now, start, lim) or _near(now, goal, lim) or _near(end, goal, lim):
                    continue
                d = _segment_distance(win[:, cols], start, goal)
                near = np.nanmin(np.where(np.isfinite(d), d, np.inf), axis=0)
                keep = cols[np.argsort(near, kind="stable")[:cap]]
                return ReplayEpisode(
                    name, int(recs[k]), tr.name, n0, start, goal, keep, len(cols) - len(keep)
                )
        raise RuntimeError(
            f"scene {name!r}: no start and goal found in {MAX_WINDOW_DRAWS} windows "
            f"(min_geodesic_m {sc.min_geodesic_m}, replay_margin_m {sc.replay_margin_m})"
        )

    def reset_env(
        self,
        state: WorldState,
        e: int,
        rng: np.random.Generator,
        *,
        scene: int | str | None = None,
        n_humans: int | None = None,
    ) -> None:
        """Start a replayed episode in env ``e`` of ``state`` (in place; its robot and
        pedestrian arrays were cleared by :meth:`heronav.sim.Simulator.reset_env`)."""
        ep = self.draw(rng, scene, n_humans)
        if len(ep.columns) > state.n_max:
            raise ValueError(f"n_humans: {len(ep.columns)} exceeds max_humans {state.n_max}")
        tr = self.tracks(ep.scene)[ep.recording]
        k_len = self.window + 1 + LOOKAHEAD_STEPS
        n0, m = ep.start_step, len(ep.columns)
        track = np.full((k_len, m, 2), np.nan)
        part = tr.pos[n0 : n0 + k_len, ep.columns]
        track[: len(part)] = part
        state.grow_waypoints(k_len)
        state.ped_wp[e] = 0.0
        state.ped_wp[e, :m, :k_len] = track.transpose(1, 0, 2)
        state.ped_wp_n[e] = 0
        state.ped_wp_n[e, :m] = k_len
        held = np.isfinite(track[..., 0])
        last = k_len - 1 - np.argmax(held[::-1], axis=0)
        state.ped_goal[e, :m] = track[last, np.arange(m)]
        now = held[0]
        state.ped_active[e, :m] = now
        state.ped_pos[e, :m][now] = track[0, now]
        dt = self.cfg.dt_s
        h = state.ped_hist.shape[2] - 1
        first = tr.first[ep.columns]
        for i in np.flatnonzero(now):
            p, f = ep.columns[i], first[i]
            idx = np.maximum(np.arange(n0 - h, n0 + 1), f)
            state.ped_hist[e, i] = tr.pos[idx, p]
            state.ped_vel[e, i] = (tr.pos[n0, p] - tr.pos[max(n0 - 1, f), p]) / dt
        state.layout[e] = -1
        state.robot_pos[e] = ep.start
        state.robot_goal[e] = ep.goal
        d = ep.goal - ep.start
        state.robot_theta[e] = float(np.arctan2(d[1], d[0]))
        self.episodes[e] = ep


def _present(pos: np.ndarray) -> np.ndarray:
    """The rows of ``pos (P, 2)`` that are positions (not NaN)."""
    return pos[np.isfinite(pos[:, 0])]


def _near(pts: np.ndarray, p: np.ndarray, lim: float) -> bool:
    """Whether a point of ``pts (P, 2)`` lies closer than ``lim`` to ``p``."""
    return bool(pts.size) and bool(np.min(np.linalg.norm(pts - p, axis=1)) < lim)


@njit(cache=True)
def replay_positions(dt, t, wp, wp_n, ped_active, ped_pos, crowd_pos, crowd_vel, entered):
    """The replayed crowd's next positions into the crowd arrays (the ORCA step's place).

    Pedestrian ``i`` of env ``e`` is at ``wp[e, i, t + 1]`` after the step, present where that
    is a position (not NaN, within ``wp_n``); its velocity is the finite difference from step
    ``t`` (zero where it enters, when it also stands at its entry point during the step, so
    that the swept collision test sees it there). ``ped_active`` becomes the presence after
    the step; ``entered`` marks the pedestrians that enter now.
    """
    n_env, n = ped_pos.shape[0], ped_pos.shape[1]
    for e in range(n_env):
        k = t[e] + 1
        for i in range(n):
            entered[e, i] = False
            if k < wp_n[e, i] and not math.isnan(wp[e, i, k, 0]):
                x, y = wp[e, i, k, 0], wp[e, i, k, 1]
                crowd_pos[e, i, 0], crowd_pos[e, i, 1] = x, y
                if not math.isnan(wp[e, i, k - 1, 0]):
                    crowd_vel[e, i, 0] = (x - wp[e, i, k - 1, 0]) / dt
                    crowd_vel[e, i, 1] = (y - wp[e, i, k - 1, 1]) / dt
                else:
                    crowd_vel[e, i, 0] = crowd_vel[e, i, 1] = 0.0
                    ped_pos[e, i, 0], ped_pos[e, i, 1] = x, y
                    entered[e, i] = True
                ped_active[e, i] = True
            else:
                crowd_pos[e, i, 0] = crowd_pos[e, i, 1] = 0.0
                crowd_vel[e, i, 0] = crowd_vel[e, i, 1] = 0.0
                ped_active[e, i] = False


@njit(cache=True)
def replay_entries(entered, ped_pos, hist):
    """The history of a pedestrian that entered this step: its entry position throughout."""
    n_env, n, n_hist = hist.shape[0], hist.shape[1], hist.shape[2]
    for e in range(n_env):
        for i in range(n):
            if entered[e, i]:
                for h in range(n_hist):
                    hist[e, i, h, 0] = ped_pos[e, i, 0]
                    hist[e, i, h, 1] = ped_pos[e, i, 1]
