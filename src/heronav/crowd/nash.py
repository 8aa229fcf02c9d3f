"""The Nash-equilibrium split of avoidance effort (paper section 4.3, Eq. 3-4).

For a pair of pedestrians, ORCA's ``u`` is the smallest change of relative velocity that avoids
collision within the horizon. Each pedestrian minimises its own change subject to
``dv_i + dv_j >= u`` (Eq. 3); the equilibria are the splits ``dv_i + dv_j = u`` (Eq. 4). We pick
one per pair from persistent personalities (DESIGN.md, "HERO-Sim"): pedestrian ``i`` has
``k_i > 0``, drawn once per identity and kept across episodes, and takes the share
``alpha(i, j) = k_i / (k_i + k_j)``, so ``alpha(i, j) + alpha(j, i) = 1``.
"""

from __future__ import annotations

import numpy as np


def personalities(identities, seed: int, *, low: float = 0.25, high: float = 4.0) -> np.ndarray:
    """Persistent personalities ``k > 0`` for pedestrian identities (ints), log-uniform.

    ``k`` depends only on ``(seed, identity)``, so a pedestrian behaves the same in every
    episode of a layout. A large ``k`` means the pedestrian yields more.
    """
    ids = np.asarray(identities, dtype=np.int64)
    if low <= 0 or high < low:
        raise ValueError(f"personality range must satisfy 0 < low <= high, got {low}, {high}")
    out = np.empty(ids.shape, dtype=np.float64)
    for idx, ident in np.ndenumerate(ids):
        rng = np.random.default_rng([int(seed), int(ident)])
        out[idx] = np.exp(rng.uniform(np.log(low), np.log(high)))
    return out


def nash_responsibility(k) -> np.ndarray:
    """``alpha[..., i, j] = k_i / (k_i + k_j)`` from personalities ``k`` of shape ``(..., N)``.

    The diagonal is 0.5 (unused: an agent is never its own neighbour).
    """
    k = np.asarray(k, dtype=np.float64)
    if np.any(~np.isfinite(k)) or np.any(k <= 0):
        raise ValueError("personalities: every k must be finite and > 0")
    ki = k[..., :, None]
    kj = k[..., None, :]
    return ki / (ki + kj)
