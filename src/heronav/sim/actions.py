"""The robot's action set and kinematics (paper section 3; DESIGN.md "Robot, actions").

Discrete actions: stop, then 5 speeds spaced exponentially in (0, v_p] (CrowdNav's rule
``(e^{(i+1)/5} - 1) / (e - 1) v_p``) times 25 headings uniform on [0, 2 pi): 126 actions, index
``1 + speed * 25 + heading``. Unicycle kinematics replace the headings by 25 rotations of the
current heading, uniform on ``[-rotation_max, rotation_max]``.
"""

from __future__ import annotations

import math

import numpy as np

N_SPEEDS: int = 5
"""Speeds of the discrete action set."""
N_HEADINGS: int = 25
"""Headings (or rotations) of the discrete action set (section 3: 25 orientations)."""
N_ACTIONS: int = 1 + N_SPEEDS * N_HEADINGS
"""126: stop plus speeds x headings."""


def speeds(v_pref: float = 1.0, n: int = N_SPEEDS) -> np.ndarray:
    """CrowdNav's exponentially spaced speeds ``(e^{(i+1)/n} - 1) / (e - 1) v_pref``."""
    i = np.arange(n, dtype=np.float64)
    return (np.exp((i + 1) / n) - 1.0) / (math.e - 1.0) * v_pref


def action_table(
    v_pref: float = 1.0,
    kinematics: str = "holonomic",
    rotation_max_rad: float = math.pi / 4,
) -> np.ndarray:
    """``(126, 2)`` action parameters.

    Holonomic: the world-frame velocity ``(vx, vy)``. Unicycle: ``(speed, rotation)``.
    Row 0 is stop; row ``1 + s * 25 + h`` has speed ``s`` and heading/rotation ``h``.
    """
    sp = speeds(v_pref)
    out = np.zeros((N_ACTIONS, 2))
    if kinematics == "holonomic":
        ang = np.arange(N_HEADINGS) * (2 * np.pi / N_HEADINGS)
        vel = sp[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)[None]
        out[1:] = vel.reshape(-1, 2)
    elif kinematics == "unicycle":
        rot = np.linspace(-rotation_max_rad, rotation_max_rad, N_HEADINGS)
        out[1:, 0] = np.repeat(sp, N_HEADINGS)
        out[1:, 1] = np.tile(rot, N_SPEEDS)
    else:
        raise ValueError(f"kinematics: {kinematics!r} is not one of ['holonomic', 'unicycle']")
    return out


def continuous_to_params(
    action: np.ndarray, v_pref: float, kinematics: str, rotation_max_rad: float
) -> np.ndarray:
    """Map continuous actions ``(..., 2)`` in ``[-1, 1]`` to action parameters.

    Holonomic: ``v_pref * a``, scaled down to norm ``v_pref``. Unicycle: speed
    ``(a0 + 1) / 2 * v_pref``, rotation ``a1 * rotation_max``.
    """
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    if kinematics == "holonomic":
        v = a * v_pref
        n = np.linalg.norm(v, axis=-1, keepdims=True)
        return v * np.where(n > v_pref, v_pref / np.maximum(n, 1e-12), 1.0)
    out = np.empty_like(a)
    out[..., 0] = (a[..., 0] + 1.0) * 0.5 * v_pref
    out[..., 1] = a[..., 1] * rotation_max_rad
    return out
