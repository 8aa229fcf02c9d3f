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

from heronav.policies.hero_net import Candidates, goal_frame_angle, rotate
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

    Returns:
        ``robot [E, A, 8]``, ``humans [E, A, N, 2(K+1) + 2]``, ``node_pos [E, A, N+1, 2]``,
        ``angle [E, A]``.
    """
    d = goal[:, None, :] - pos
    angle = goal_frame_angle(d[..., 0], d[..., 1])
    dist = torch.linalg.vector_norm(d, dim=-1, keepdim=True)
    vg = rotate(vel, angle)
    rel_heading = theta - angle
    if not motion:
        vg = torch.zeros_like(vg)
        rel_heading = torch.zeros_like(rel_heading)
    ones = torch.ones_like(dist)
    robot = torch.cat(
        (
            dist,
            vg,
            ones * v_pref,
            ones * robot_radius,
            t_frac[..., None],
            torch.cos(rel_heading)[..., None],
            torch.sin(rel_heading)[..., None],
        ),
        dim=-1,
    )
    rel = traj[:, None] - pos[:, :, None, None, :]  # [E, A, N, K+1, 2]
    rel_g = rotate(rel, angle[..., None, None])
    now = rel[..., 0, :]
    gap = torch.linalg.vector_norm(now, dim=-1, keepdim=True) - (robot_radius + human_radius)
    e, a, n = rel.shape[:3]
    humans = torch.cat((rel_g.reshape(e, a, n, -1), gap, torch.full_like(gap, human_radius)), -1)
    vis = mask[:, None, :, None]
    humans = torch.where(vis, humans, torch.zeros_like(humans))
    node_pos = torch.cat((torch.zeros_like(now[..., :1, :]), now), dim=-2)
    node_pos = torch.where(
        torch.cat((torch.ones_like(vis[..., :1, :]), vis), dim=-2),
        node_pos,
        torch.zeros_like(node_pos),
    )
    return robot, humans, node_pos, angle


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
    **radii: Any,
) -> Candidates:
    """:class:`Candidates` of ``A`` poses per env, the map window centred at ``center [E, 2]``."""
    robot, humans, node_pos, angle = node_inputs(pos, vel, theta, t_frac, goal, traj, mask, **radii)
    return Candidates(
        robot=robot,
        humans=humans,
        node_pos=node_pos,
        mask=mask,
        offset=pos - center[:, None, :],
        angle=angle,
        goal_rel=goal - center,
        maps=maps,
    )
