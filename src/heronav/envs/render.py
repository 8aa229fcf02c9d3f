"""Rendering: ``rgb_array`` frames (OpenCV), an episode recorder (GIF, or MP4 with
``imageio[ffmpeg]``) and a static trajectory figure in the style of the paper's Fig. 1 (robot
path in red, start circle, goal star, numbered pedestrians, the semantic layout underneath).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from heronav.layouts.categories import COLOURS
from heronav.sim import OUTCOMES, Simulator, WorldState

FRAME_PX: int = 512
"""Longest side of a frame in pixels."""
_PED_COLOURS = np.array(
    [[31, 119, 180], [44, 160, 44], [148, 103, 189], [140, 86, 75], [227, 119, 194],
     [127, 127, 127], [188, 189, 34], [23, 190, 207], [255, 127, 14], [57, 59, 121]],
    dtype=np.uint8,
)  # fmt: skip


def _extent(sim: Simulator, state: WorldState, e: int) -> tuple[float, float, float, float]:
    li = int(state.layout[e])
    if li >= 0:
        return sim.layout(li).extent_m
    sc = sim.cfg.scenario
    half = max(
        sc.circle_radius_m, sc.square_width_m / 2 if sc.crowd_rule != "circle_crossing" else 0
    )
    half += 1.5
    return (-half, half, -half, half)


class _Canvas:
    def __init__(self, extent: tuple[float, float, float, float], px: int) -> None:
        x0, x1, y0, y1 = extent
        self.x0, self.y1 = x0, y1
        self.scale = px / max(x1 - x0, y1 - y0)
        self.w = int(round((x1 - x0) * self.scale))
        self.h = int(round((y1 - y0) * self.scale))

    def pt(self, xy: np.ndarray) -> tuple[int, int]:
        return (
            int(round((xy[0] - self.x0) * self.scale)),
            int(round((self.y1 - xy[1]) * self.scale)),
        )

    def r(self, m: float) -> int:
        return max(1, int(round(m * self.scale)))


def _background(sim: Simulator, state: WorldState, e: int, cv: _Canvas) -> np.ndarray:
    li = int(state.layout[e])
    if li < 0:
        return np.full((cv.h, cv.w, 3), 250, dtype=np.uint8)
    img = COLOURS[sim.layout(li).semantic][::-1]
    return cv2.resize(img, (cv.w, cv.h), interpolation=cv2.INTER_NEAREST).copy()


def draw_frame(
    sim: Simulator,
    trajectory: Sequence[WorldState],
    *,
    env_index: int = 0,
    info: dict[str, Any] | None = None,
    px: int = FRAME_PX,
) -> np.ndarray:
    """An RGB frame ``(H, W, 3)`` uint8 of the last state of ``trajectory`` (env ``env_index``):
    the layout, the observation window, the robot's path so far (red), start, goal, numbered
    pedestrians (visible ones outlined in black)."""
    e = env_index
    st = trajectory[-1]
    cv = _Canvas(_extent(sim, st, e), px)
    img = _background(sim, st, e, cv)
    cfg = sim.cfg
    half = cfg.observation.window_m / 2
    rp = st.robot_pos[e]
    cv2.rectangle(img, cv.pt(rp + [-half, half]), cv.pt(rp + [half, -half]), (120, 120, 120), 1)
    path = np.array([s.robot_pos[e] for s in trajectory])
    if len(path) > 1:
        pts = np.array([cv.pt(p) for p in path], dtype=np.int32)
        cv2.polylines(img, [pts], False, (220, 30, 30), 2, cv2.LINE_AA)
    cv2.circle(img, cv.pt(path[0]), cv.r(0.15), (220, 30, 30), 2, cv2.LINE_AA)
    g = cv.pt(st.robot_goal[e])
    cv2.drawMarker(img, g, (220, 30, 30), cv2.MARKER_STAR, cv.r(0.6), 2, cv2.LINE_AA)
    d = np.abs(st.ped_pos[e] - rp)
    vis = (d <= half).all(axis=1)
    for i in np.flatnonzero(st.ped_active[e]):
        c = tuple(int(v) for v in _PED_COLOURS[i % len(_PED_COLOURS)])
        p = cv.pt(st.ped_pos[e, i])
        cv2.circle(img, p, cv.r(cfg.crowd.radius_m), c, -1, cv2.LINE_AA)
        if vis[i]:
            cv2.circle(img, p, cv.r(cfg.crowd.radius_m), (0, 0, 0), 1, cv2.LINE_AA)
        cv2.putText(
            img, str(i), (p[0] - 4, p[1] + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1
        )
    cv2.circle(img, cv.pt(rp), cv.r(cfg.robot.radius_m), (220, 30, 30), -1, cv2.LINE_AA)
    th = float(st.robot_theta[e])
    tip = rp + cfg.robot.radius_m * np.array([np.cos(th), np.sin(th)])
    cv2.line(img, cv.pt(rp), cv.pt(tip), (255, 255, 255), 1, cv2.LINE_AA)
    text = f"t={int(st.t[e])}"
    if info is not None and int(info.get("outcome", 0)):
        text += f" {OUTCOMES[int(info['outcome'])]}"
    cv2.putText(img, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    return img


def run_episode(
    env: Any,
    act: Callable[[Any, dict[str, np.ndarray]], Any],
    *,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
) -> tuple[list[WorldState], list[dict[str, Any]]]:
    """Roll out one episode of a :class:`~heronav.envs.HeroNavEnv`; returns states and infos.

    ``act(env, obs)`` returns the env action.
    """
    obs, info = env.reset(seed=seed, options=options)
    states, infos = [env.state.copy()], [info]
    while True:
        obs, _, term, trunc, info = env.step(act(env, obs))
        states.append(env.state.copy())
        infos.append(info)
        if term or trunc:
            return states, infos


def record(
    sim: Simulator,
    states: Sequence[WorldState],
    infos: Sequence[dict[str, Any]],
    path: str | Path,
    *,
    fps: int = 4,
    px: int = FRAME_PX,
) -> Path:
    """Write the episode's frames to a GIF (or MP4, which needs ``imageio[ffmpeg]``)."""
    import imageio.v2 as imageio

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    frames = [draw_frame(sim, states[: k + 1], info=infos[k], px=px) for k in range(len(states))]
    frames += [frames[-1]] * fps  # hold the last frame for a second
    if out.suffix.lower() == ".gif":
        imageio.mimsave(out, frames, duration=1000 / fps, loop=0)
    elif out.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError as exc:
            raise RuntimeError("MP4 needs imageio-ffmpeg: pip install 'imageio[ffmpeg]'") from exc
        imageio.mimsave(out, frames, fps=fps, macro_block_size=1)
    else:
        raise ValueError(f"path: {out.name!r} must end in .gif or .mp4")
    return out


def trajectory_figure(
    sim: Simulator,
    states: Sequence[WorldState],
    path: str | Path,
    *,
    title: str = "",
    env_index: int = 0,
    dpi: int = 120,
) -> Path:
    """A static figure in the style of the paper's Fig. 1: the semantic layout, the robot's path
    in red from a start circle to a goal star, each pedestrian's track with its number, its
    discs fading in with time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    e = env_index
    first, last = states[0], states[-1]
    x0, x1, y0, y1 = _extent(sim, first, e)
    fig, ax = plt.subplots(figsize=(6.0, 6.0 * (y1 - y0) / max(x1 - x0, 1e-9) + 0.3))
    li = int(first.layout[e])
    if li >= 0:
        ax.imshow(
            COLOURS[sim.layout(li).semantic],
            origin="lower",
            extent=(x0, x1, y0, y1),
            interpolation="nearest",
        )
    rob = np.array([s.robot_pos[e] for s in states])
    ped = np.array([s.ped_pos[e] for s in states])
    active = first.ped_active[e]
    n_t = len(states)
    stride = max(1, n_t // 8)
    for i in np.flatnonzero(active):
        c = _PED_COLOURS[i % len(_PED_COLOURS)] / 255
        ax.plot(ped[:, i, 0], ped[:, i, 1], "-", color=c, lw=1.0, alpha=0.8)
        for k in range(0, n_t, stride):
            a = 0.15 + 0.6 * k / max(n_t - 1, 1)
            ax.add_patch(plt.Circle(ped[k, i], sim.cfg.crowd.radius_m, color=c, alpha=a, lw=0))
        ax.add_patch(plt.Circle(ped[-1, i], sim.cfg.crowd.radius_m, color=c, alpha=0.9, lw=0))
        ax.text(*ped[-1, i], str(i), ha="center", va="center", fontsize=7, color="white")
    ax.plot(rob[:, 0], rob[:, 1], "-", color="red", lw=2.0, label="robot")
    ax.plot(*rob[0], "o", mfc="none", mec="red", ms=10, mew=2, label="start")
    ax.plot(*first.robot_goal[e], "*", color="red", mec="k", ms=16, label="goal")
    ax.add_patch(plt.Circle(rob[-1], sim.cfg.robot.radius_m, color="red", alpha=0.9))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(title or f"t = {int(last.t[e])} steps", fontsize=9)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
