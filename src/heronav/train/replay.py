"""Replay memory of observed states and their transitions (DESIGN.md "Learning").

Each record is one observed state: the value network's raw inputs (a
:class:`~heronav.policies.hero_net.Candidates` with ``A = 1``, the map window bit-packed), the
GRU state entering it, and, when the robot acted from it, the reward, whether the step was
terminal and the index of the next state's record. Storing states once (not ``(s, s')``
pairs) halves the memory; a ring buffer with per-slot generations detects a next state that
was overwritten. Also kept: the Monte Carlo return of the state and whether its episode succeeded
(imitation targets).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from heronav.common.files import atomic_file
from heronav.policies.graph_policy import HUMAN_DIM, ROBOT_DIM, GraphObserved
from heronav.policies.hero_net import ROBOT_FEATURES, Candidates

_TRANSITION = (
    "reward", "terminal", "nxt", "nxt_gen", "ret", "success", "has_tr", "gen",
    "n_ret", "n_disc", "n_idx", "n_gen", "action",
)  # fmt: skip


class TransitionMemory:
    """The ring buffer's transition bookkeeping, whatever a record's features are: rewards,
    links to the next record, n-step targets, generations, the action taken, and the
    persistence of every field. Subclasses add their feature arrays and name them in
    ``_FIELDS``.

    Args:
        capacity: records kept.
    """

    _FIELDS: tuple[str, ...] = ()
    maps: np.ndarray | None = None

    def __init__(self, capacity: int) -> None:
        c = int(capacity)
        if c < 1:
            raise ValueError(f"capacity: {capacity} must be >= 1")
        self.capacity = c
        self.reward = np.zeros(c, np.float32)
        self.terminal = np.zeros(c, bool)
        self.nxt = np.full(c, -1, np.int64)
        self.nxt_gen = np.zeros(c, np.int64)
        self.ret = np.zeros(c, np.float32)
        self.success = np.zeros(c, bool)
        self.has_tr = np.zeros(c, bool)
        self.gen = np.full(c, -1, np.int64)
        # n-step targets: n_ret + n_disc V(record n_idx), n_disc = 0 where the episode ended.
        self.n_ret = np.zeros(c, np.float32)
        self.n_disc = np.zeros(c, np.float32)
        self.n_idx = np.full(c, -1, np.int64)
        self.n_gen = np.zeros(c, np.int64)
        self.action = np.full(c, -1, np.int64)
        """The action index taken from each record (-1: none recorded)."""
        self.count = 0
        """Records ever added (the generation of the next one)."""

    def __len__(self) -> int:
        return min(self.count, self.capacity)

    def _claim(self) -> int:
        """The slot of a new record, its transition fields cleared."""
        i = self.count % self.capacity
        self.has_tr[i] = False
        self.nxt[i] = -1
        self.ret[i] = 0.0
        self.success[i] = False
        self.action[i] = -1
        self.gen[i] = self.count
        self.count += 1
        return i

    def set_transition(self, i: int, reward: float, terminal: bool, action: int = -1) -> None:
        """The robot acted from record ``i``: its reward, whether the step ended the task and
        the action's index."""
        self.reward[i] = reward
        self.terminal[i] = terminal
        self.action[i] = action
        self.has_tr[i] = True

    def link(self, i: int, j: int) -> None:
        """Record ``j`` is the state after record ``i``'s step."""
        self.nxt[i] = j
        self.nxt_gen[i] = self.gen[j]

    def set_n_step(
        self, chain: list[int], rewards: list[float], after: int, n: int, g: float
    ) -> None:
        """n-step targets of one episode's records ``chain`` (in order) with their rewards;
        ``after``: the record of the state after the last step (-1: the episode ended there)."""
        m = len(chain)
        for i in range(m):
            k = min(n, m - i)
            ret = 0.0
            for j in range(k - 1, -1, -1):
                ret = rewards[i + j] + g * ret
            j = chain[i + k] if i + k < m else after
            self.n_ret[chain[i]] = ret
            self.n_disc[chain[i]] = g**k if j >= 0 else 0.0
            self.n_idx[chain[i]] = max(j, 0)
            self.n_gen[chain[i]] = self.gen[j] if j >= 0 else -1

    def valid(self, need_next: bool, successful: bool = False) -> np.ndarray:
        """Slots usable for training: with a transition and, for TD targets of non-terminal
        steps, a next state that is still stored; ``successful``: of episodes that reached
        the goal only."""
        n = len(self)
        ok = self.has_tr[:n].copy()
        if successful:
            ok &= self.success[:n]
        if need_next:
            live = self.gen[self.n_idx[:n]] == self.n_gen[:n]
            ok &= (self.n_disc[:n] == 0.0) | live
        return np.flatnonzero(ok)

    def _pack_map(self, i: int, window: np.ndarray | None, e: int) -> None:
        if self.maps is not None:
            if window is None:
                raise ValueError("window: this buffer stores maps")
            self.maps[i] = np.packbits(window[e].astype(bool), axis=0)

    def _unpack_maps(self, idx: np.ndarray, channels: int) -> torch.Tensor | None:
        if self.maps is None:
            return None
        return torch.from_numpy(np.unpackbits(self.maps[idx], axis=1, count=channels)).float()

    # -------------------------------------------------------------- persistence
    def save(self, path: str | Path) -> None:
        """Write the filled slots of the buffer (``.npz``, uncompressed) atomically."""
        n = len(self)  # the filled slots only
        arrays = {k: getattr(self, k)[:n] for k in (*self._FIELDS, *_TRANSITION)}
        if self.maps is not None:
            arrays["maps"] = self.maps[:n]
        arrays["count"] = np.array(self.count)
        with atomic_file(path) as f:
            np.savez(f, **arrays)

    def load(self, path: str | Path) -> None:
        """Restore a buffer written by :meth:`save` (same shapes)."""
        with np.load(path) as z:
            count = int(z["count"])
            n = min(count, self.capacity)
            maps = ("maps",) if self.maps is not None else ()
            for k in (*self._FIELDS, *_TRANSITION, *maps):
                want = (n, *getattr(self, k).shape[1:])
                if k not in z:
                    raise ValueError(f"replay {path}: field {k} is missing")
                got = z[k].shape
                if got != want:
                    raise ValueError(f"replay {path}: field {k} has shape {got}, expected {want}")
                getattr(self, k)[:n] = z[k]
            self.count = count


class ReplayBuffer(TransitionMemory):
    """Ring buffer of HERO's observed states (:class:`Candidates`, ``A = 1``).

    Args:
        capacity: records kept.
        n_humans: pedestrian slots (``max_humans``).
        human_features: pedestrian node width.
        hidden: GRU state size.
        map_shape: ``(C, S, S)`` of the map window, or None.
    """

    _FIELDS = ("robot", "humans", "node_pos", "mask", "angle", "goal_rel", "h_in")

    def __init__(
        self,
        capacity: int,
        *,
        n_humans: int,
        human_features: int,
        hidden: int,
        map_shape: tuple[int, int, int] | None,
    ) -> None:
        super().__init__(capacity)
        c = self.capacity
        self.n_humans = n_humans
        self.map_shape = map_shape
        self.robot = np.zeros((c, ROBOT_FEATURES), np.float32)
        self.humans = np.zeros((c, n_humans, human_features), np.float32)
        self.node_pos = np.zeros((c, n_humans + 1, 2), np.float32)
        self.mask = np.zeros((c, n_humans), bool)
        self.angle = np.zeros(c, np.float32)
        self.goal_rel = np.zeros((c, 2), np.float32)
        self.h_in = np.zeros((c, hidden), np.float32)
        self.maps = (
            np.zeros((c, (map_shape[0] + 7) // 8, map_shape[1], map_shape[2]), np.uint8)
            if map_shape is not None
            else None
        )

    def add(self, cur: Candidates, e: int, h_in: torch.Tensor, window: np.ndarray | None) -> int:
        """Store env ``e`` of ``cur`` (``A = 1``) with the GRU state ``h_in [E, H]``; returns the
        slot. The map ``window [E, C, S, S]`` is stored bit-packed."""
        i = self._claim()
        n = cur.mask.shape[1]
        self.robot[i] = cur.robot[e, 0].numpy()
        self.humans[i] = 0.0
        self.humans[i, :n] = cur.humans[e, 0].numpy()
        self.node_pos[i] = 0.0
        self.node_pos[i, : n + 1] = cur.node_pos[e, 0].numpy()
        self.mask[i] = False
        self.mask[i, :n] = cur.mask[e].numpy()
        self.angle[i] = float(cur.angle[e, 0])
        self.goal_rel[i] = cur.goal_rel[e].numpy()
        self.h_in[i] = h_in[e].numpy()
        self._pack_map(i, window, e)
        return i

    def candidates(self, idx: np.ndarray) -> tuple[Candidates, torch.Tensor]:
        """The records ``idx`` as network inputs (``A = 1``) and their GRU states."""
        t = torch.from_numpy
        maps = None if self.map_shape is None else self._unpack_maps(idx, self.map_shape[0])
        b = len(idx)
        return (
            Candidates(
                robot=t(self.robot[idx])[:, None],
                humans=t(self.humans[idx])[:, None],
                node_pos=t(self.node_pos[idx])[:, None],
                mask=t(self.mask[idx]),
                offset=torch.zeros(b, 1, 2),
                angle=t(self.angle[idx])[:, None],
                goal_rel=t(self.goal_rel[idx]),
                maps=maps,
            ),
            t(self.h_in[idx]),
        )


class GraphReplay(TransitionMemory):
    """Ring buffer of the graph baselines' observed states
    (:class:`~heronav.policies.graph_policy.GraphObserved`): robot and pedestrian states in
    every slot of the observation (so that a record and the next one align pedestrian by
    pedestrian, the state predictor's targets), the robot's world position, the goal and the
    map window (bit-packed).

    Args:
        capacity: records kept.
        n_humans: pedestrian slots (``max_humans``).
        map_shape: ``(C, S, S)`` of the map window, or None.
    """

    _FIELDS = ("robot", "humans", "mask", "pos", "goal_rel")

    def __init__(
        self, capacity: int, *, n_humans: int, map_shape: tuple[int, int, int] | None
    ) -> None:
        super().__init__(capacity)
        c = self.capacity
        self.map_shape = map_shape
        self.robot = np.zeros((c, ROBOT_DIM), np.float32)
        self.humans = np.zeros((c, n_humans, HUMAN_DIM), np.float32)
        self.mask = np.zeros((c, n_humans), bool)
        self.pos = np.zeros((c, 2), np.float64)
        self.goal_rel = np.zeros((c, 2), np.float32)
        self.maps = (
            np.zeros((c, (map_shape[0] + 7) // 8, map_shape[1], map_shape[2]), np.uint8)
            if map_shape is not None
            else None
        )

    def add(self, o: GraphObserved, e: int) -> int:
        """Store env ``e`` of ``o``; returns the slot."""
        i = self._claim()
        self.robot[i] = o.robot[e].numpy()
        self.humans[i] = o.humans[e].numpy()
        self.mask[i] = o.mask[e].numpy()
        self.pos[i] = o.pos[e]
        self.goal_rel[i] = o.goal_rel[e].numpy()
        self._pack_map(i, o.window, e)
        return i

    def slots(self, *idx: np.ndarray) -> np.ndarray:
        """The pedestrian slots visible in any of the records ``idx`` (at least one)."""
        used = np.zeros(self.mask.shape[1], bool)
        for i in idx:
            used |= self.mask[i].any(axis=0)
        keep = np.flatnonzero(used)
        return keep if keep.size else np.zeros(1, np.int64)

    def batch(
        self, idx: np.ndarray, keep: np.ndarray | None = None
    ) -> dict[str, torch.Tensor | None]:
        """The records ``idx`` as tensors: ``robot``, ``humans``, ``mask``, ``goal_rel``,
        ``maps`` (or None), ``pos`` (float64). Only the pedestrian slots ``keep`` (default:
        :meth:`slots` of ``idx``) are taken: the graphs then have as many nodes as the most
        crowded record, not ``max_humans``, and the networks give the same outputs (a masked
        slot changes nothing)."""
        t = torch.from_numpy
        keep = self.slots(idx) if keep is None else keep
        return {
            "robot": t(self.robot[idx]),
            "humans": t(self.humans[idx][:, keep]),
            "mask": t(self.mask[idx][:, keep]),
            "goal_rel": t(self.goal_rel[idx]),
            "pos": t(self.pos[idx]),
            "maps": None if self.map_shape is None else self._unpack_maps(idx, self.map_shape[0]),
        }
