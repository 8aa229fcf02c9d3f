"""Raw inputs of the HERO value network from what the robot observes (paper sections 3, 5).

The robot knows its own state exactly, sees the visible pedestrians' position histories (no
velocities), and their futures come from the STGCN predictor (section 5.1). Everything here is
in the goal frame of CrowdNav (x toward the goal), relative to the robot.

A state's pedestrian node is ``[p_t, p_{t+1}, ..., p_{t+K}]`` (observed now, then predicted),
the surface gap and the radius. For a candidate next state ``S'`` of the lookahead the same
node is ``[p_{t+1}, ..., p_{t+K+1}]``, all predicted from the histories at ``t``
(docs/decisions.md "Predicted pedestrians").
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numba import njit

from heronav.policies.hero_net import MIN_EDGE_DISTANCE_M, Candidates
from heronav.predict import Predictor
from heronav.predict.gaussian import to_positions


def predict_futures(
    predictor: Predictor, histories: np.ndarray, mask: np.ndarray, steps: int
) -> torch.Tensor:
    """``[E, N, steps, 2]`` most-likely future positions of every visible pedestrian.

    One batched STGCN call over the envs (padding pedestrians masked out of the graph).

    Args:
        predictor: trained at the env's step (the simulator model, 0.25 s).
        histories: ``[E, N, >= obs_len, 2]`` positions, oldest first (the observation leaf).
        mask: ``[E, N]`` visible.
        steps: how many future steps to return (at most the predictor's horizon).
    """
    if steps > predictor.pred_len:
        raise ValueError(f"steps: {steps} exceeds the predictor's horizon {predictor.pred_len}")
    h = torch.from_numpy(np.ascontiguousarray(histories[:, :, -predictor.obs_len :], np.float32))
    m = torch.from_numpy(np.asarray(mask, dtype=bool))
    e, n = m.shape
    if n == 0 or not bool(m.any()):
        return h[:, :, -1:].expand(e, n, steps, 2).clone()
    with torch.inference_mode():
        params = predictor.model(h, m)
        pos = to_positions(params[..., :steps, :2], h[:, :, -1])
    return pos.clone()


def node_inputs(
    pos: torch.Tensor,
    vel: torch.Tensor,
    theta: torch.Tensor,
    t_frac: torch.Tensor,
    goal: torch.Tensor,
    traj: torch.Tensor,
    mask: torch.Tensor,
    *,
    robot_radius: float,
    v_pref: float,
    human_radius: float,
    motion: bool = False,
    goal_dist: np.ndarray | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Robot and pedestrian node inputs of ``A`` robot poses per env.

    ``motion``: the robot node shows its velocity and heading (unicycle kinematics, where the
    heading limits the next action); otherwise those entries are zero and one (holonomic: they
    do not constrain the next action, and through them a value fitted to demonstrations
    rewards the demonstrator's choice of velocity instead of where it leads; docs/decisions.md
    "State and frames").

    Args:
        pos, vel: ``[E, A, 2]`` robot position and velocity (world).
        theta, t_frac: ``[E, A]`` heading and elapsed fraction of the episode.
        goal: ``[E, 2]``.
        traj: ``[E, N, K+1, 2]`` pedestrian positions (now, then ``K`` ahead) in world axes.
        mask: ``[E, N]`` bool.
        goal_dist: ``[E, A]`` distance to the goal to show in the robot node instead of the
            straight line (the geodesic one, :class:`HeroConfig` ``goal_distance``); entries
            below 0 keep the straight line.

    Returns:
        ``robot [E, A, 8]``, ``humans [E, A, N, 2(K+1) + 2]``, ``node_pos [E, A, N+1, 2]``,
        ``angle [E, A]``.
    """
    f32 = np.float32
    e, a = pos.shape[:2]
    n, k1 = traj.shape[1], traj.shape[2]
    robot = np.empty((e, a, 8), f32)
    humans = np.empty((e, a, n, 2 * k1 + 2), f32)
    node_pos = np.empty((e, a, n + 1, 2), f32)
    angle = np.empty((e, a), f32)
    gd = np.full((e, a), -1.0, f32) if goal_dist is None else np.ascontiguousarray(goal_dist, f32)
    _node_kernel(
        *(np.ascontiguousarray(x.numpy(), f32) for x in (pos, vel, theta, t_frac, goal, traj)),
        np.ascontiguousarray(mask.numpy(), bool),
        gd,
        float(robot_radius),
        float(v_pref),
        float(human_radius),
        bool(motion),
        robot,
        humans,
        node_pos,
        angle,
    )
    t = torch.from_numpy
    return t(robot), t(humans), t(node_pos), t(angle)


@njit(cache=True)
def _node_kernel(
    pos, vel, theta, t_frac, goal, traj, mask, goal_dist, r_robot, v_pref, r_human, motion,
    robot, humans, node_pos, angle,
):  # fmt: skip
    """:func:`node_inputs` over every env, pose and pedestrian (one compiled pass: at decision
    time the same work in tensor operations costs more in dispatch than in arithmetic)."""
    n_env, n_pose = pos.shape[:2]
    n_ped, k1 = traj.shape[1], traj.shape[2]
    for e in range(n_env):
        for a in range(n_pose):
            px, py = pos[e, a, 0], pos[e, a, 1]
            dx, dy = goal[e, 0] - px, goal[e, 1] - py
            ang = np.arctan2(dy, dx)
            c, s = np.cos(ang), np.sin(ang)
            angle[e, a] = ang
            vx = vy = rh = 0.0
            if motion:
                vx = c * vel[e, a, 0] + s * vel[e, a, 1]
                vy = -s * vel[e, a, 0] + c * vel[e, a, 1]
                rh = theta[e, a] - ang
            ro = robot[e, a]
            ro[0] = goal_dist[e, a] if goal_dist[e, a] >= 0.0 else np.sqrt(dx * dx + dy * dy)
            ro[1], ro[2] = vx, vy
            ro[3], ro[4] = v_pref, r_robot
            ro[5] = t_frac[e, a]
            ro[6], ro[7] = np.cos(rh), np.sin(rh)
            node_pos[e, a, 0, 0] = node_pos[e, a, 0, 1] = 0.0
            for i in range(n_ped):
                hu = humans[e, a, i]
                if not mask[e, i]:
                    hu[:] = 0.0
                    node_pos[e, a, i + 1, 0] = node_pos[e, a, i + 1, 1] = 0.0
                    continue
                for k in range(k1):
                    rx, ry = traj[e, i, k, 0] - px, traj[e, i, k, 1] - py
                    hu[2 * k] = c * rx + s * ry
                    hu[2 * k + 1] = -s * rx + c * ry
                    if k == 0:
                        node_pos[e, a, i + 1, 0], node_pos[e, a, i + 1, 1] = rx, ry
                nx, ny = node_pos[e, a, i + 1, 0], node_pos[e, a, i + 1, 1]
                hu[2 * k1] = np.sqrt(nx * nx + ny * ny) - (r_robot + r_human)
                hu[2 * k1 + 1] = r_human


def make_candidates(
    pos: torch.Tensor,
    vel: torch.Tensor,
    theta: torch.Tensor,
    t_frac: torch.Tensor,
    goal: torch.Tensor,
    traj: torch.Tensor,
    mask: torch.Tensor,
    center: torch.Tensor,
    maps: torch.Tensor | None,
    goal_dist: np.ndarray | None = None,
    frame: np.ndarray | None = None,
    **radii: Any,
) -> Candidates:
    """:class:`Candidates` of ``A`` poses per env, the map window centred at ``center [E, 2]``
    (``goal_dist``: as :func:`node_inputs`).

    ``frame [E]`` (radians, or None for zeros) is the angle of the map channel's frame against
    the world's axes: its world-frame inputs (the poses' offsets from the window centre, their
    goal-frame angles and the goal's position) are expressed in axes turned by ``frame``. The
    window itself is not turned, so only an env whose window is the same in every orientation
    (open space) may have a non-zero frame (:meth:`heronav.policies.discrete.ActionSetPolicy.
    episode_frames`)."""
    robot, humans, node_pos, angle = node_inputs(
        pos, vel, theta, t_frac, goal, traj, mask, goal_dist=goal_dist, **radii
    )
    adj = np.empty((*node_pos.shape[:-1], node_pos.shape[-2]), np.float32)
    _adjacency_kernel(node_pos.numpy(), mask.numpy(), MIN_EDGE_DISTANCE_M, adj)
    offset, goal_rel = pos - center[:, None, :], goal - center
    if frame is not None and np.any(frame != 0.0):
        phi = torch.as_tensor(frame, dtype=pos.dtype)
        offset, goal_rel = _turn(offset, -phi[:, None]), _turn(goal_rel, -phi)
        angle = angle - phi[:, None]
    return Candidates(
        robot=robot,
        humans=humans,
        node_pos=node_pos,
        mask=mask,
        offset=offset,
        angle=angle,
        goal_rel=goal_rel,
        maps=maps,
        adj=torch.from_numpy(adj),
    )


def _turn(v: torch.Tensor, phi: torch.Tensor) -> torch.Tensor:
    """Vectors ``v [..., 2]`` turned by ``phi`` (broadcast over ``v``'s leading axes)."""
    c, s = torch.cos(phi), torch.sin(phi)
    return torch.stack((c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]), dim=-1)


@njit(cache=True)
def _adjacency_kernel(node_pos, mask, d_min, out):
    """:meth:`~heronav.policies.hero_net.SocialChannel.adjacency` of every env and pose
    (Eq. 5's ``D^-1/2 (A + I) D^-1/2`` of ``1 / max(d_ij, d_min)`` between visible nodes, the
    robot node 0 always visible), compiled for the lookahead's 126 graphs per decision."""
    n_env, n_pose, n_node = node_pos.shape[:3]
    deg = np.empty(n_node)
    for e in range(n_env):
        for a in range(n_pose):
            w = out[e, a]
            p = node_pos[e, a]
            for i in range(n_node):
                w[i, i] = 1.0
                vis_i = i == 0 or mask[e, i - 1]
                for j in range(i + 1, n_node):
                    v = 0.0
                    if vis_i and (j == 0 or mask[e, j - 1]):
                        dx, dy = p[i, 0] - p[j, 0], p[i, 1] - p[j, 1]
                        v = 1.0 / max(np.sqrt(dx * dx + dy * dy), d_min)
                    w[i, j] = w[j, i] = v
            for i in range(n_node):
                s = 0.0
                for j in range(n_node):
                    s += w[i, j]
                deg[i] = 1.0 / np.sqrt(s)
            for i in range(n_node):
                for j in range(n_node):
                    w[i, j] *= deg[i] * deg[j]
