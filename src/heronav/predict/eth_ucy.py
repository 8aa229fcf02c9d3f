"""ETH/UCY loader: the Social-GAN leave-one-scene-out splits, vendored under ``data/eth_ucy``.

Windowing follows the Social-GAN / Social-STGCNN rules (notes/stgcn.md section 2.1): per file,
sliding windows of ``obs_len + pred_len`` consecutive annotated frames with stride 1; a
pedestrian is kept if annotated at every frame of the window; a window is kept if it has at
least ``min_peds`` (2) such pedestrians. One step is 0.4 s by the benchmark's convention.
"""

from __future__ import annotations

import gzip
import io
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # windows imports torch; the replay of heronav.sim reads the files without it
    from heronav.predict.windows import TrajectoryWindows

SCENES: tuple[str, ...] = ("eth", "hotel", "univ", "zara1", "zara2")
"""The five benchmark scenes (leave-one-scene-out splits)."""
SPLITS: tuple[str, ...] = ("train", "val", "test")
RECORDINGS: tuple[str, ...] = (
    "biwi_eth",
    "biwi_hotel",
    "crowds_zara01",
    "crowds_zara02",
    "crowds_zara03",
    "students001",
    "students003",
    "uni_examples",
)
"""The eight recordings of the benchmark."""
TEST_RECORDINGS: dict[str, tuple[str, ...]] = {
    "eth": ("biwi_eth",),
    "hotel": ("biwi_hotel",),
    "univ": ("students001", "students003"),
    "zara1": ("crowds_zara01",),
    "zara2": ("crowds_zara02",),
}
"""Recordings held out by each leave-one-scene-out split."""
DT_S = 0.4
"""Time step of the benchmark files (by convention; see the data README about ETH)."""


def data_dir() -> Path:
    """Folder of the vendored ``*.txt.gz`` files."""
    return Path(str(resources.files("heronav.predict") / "data" / "eth_ucy"))


def split_files(scene: str, split: str) -> list[str]:
    """Basenames (without ``.gz``) of the files of ``split`` for held-out ``scene``.

    ``test`` is the held-out recording(s), whole; ``train`` / ``val`` are the ``_train`` /
    ``_val`` temporal cuts of every other recording (the layout of the shared data folder).
    """
    check_scene(scene)
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}: expected one of {SPLITS}")
    held = TEST_RECORDINGS[scene]
    if split == "test":
        return [f"{r}.txt" for r in held]
    return [f"{r}_{split}.txt" for r in RECORDINGS if r not in held]


def check_scene(scene: str) -> None:
    """Raise ``ValueError`` naming the scenes if ``scene`` is not one of them."""
    if scene not in SCENES:
        raise ValueError(f"unknown ETH/UCY scene {scene!r}: expected one of {SCENES}")


def read_annotations(path: str | Path) -> np.ndarray:
    """Read a ``frame ped x y`` file (plain or ``.gz``) into ``[L, 4]`` float64.

    Raises:
        ValueError: naming the file, the line and the value when a line does not hold four
            finite numbers or a frame/pedestrian id is not an integer.
    """
    path = Path(path)
    raw = path.read_bytes()
    try:
        if path.suffix == ".gz":
            raw = gzip.decompress(raw)
        text = raw.decode("utf-8")
    except (OSError, EOFError, UnicodeDecodeError) as err:  # not gzip, cut short, not text
        raise ValueError(f"{path}: cannot read 'frame ped x y' text ({err})") from err
    try:
        arr = np.loadtxt(io.StringIO(text), dtype=np.float64, ndmin=2)
        ok = arr.shape[1] == 4 and bool(np.isfinite(arr).all())
    except ValueError:
        ok = False
    if not ok:
        _raise_bad_line(path, text)
    ids = arr[:, :2]
    if np.any(ids != np.round(ids)):
        line = int(np.nonzero(np.any(ids != np.round(ids), axis=1))[0][0]) + 1
        raise ValueError(f"{path}: line {line}: frame and pedestrian ids must be integers")
    return arr


def _raise_bad_line(path: Path, text: str) -> None:
    for i, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.split()
        if len(fields) != 4:
            raise ValueError(
                f"{path}: line {i}: {line!r} has {len(fields)} fields, expected 4 "
                "(frame ped x y, tab-separated)"
            )
        for f in fields:
            try:
                v = float(f)
            except ValueError:
                raise ValueError(f"{path}: line {i}: {f!r} is not a number") from None
            if not np.isfinite(v):
                raise ValueError(f"{path}: line {i}: {f!r} is not finite")
    raise ValueError(f"{path}: no data lines, expected 'frame ped x y' rows")


def windows_from_annotations(
    ann: np.ndarray,
    *,
    obs_len: int = 8,
    pred_len: int = 12,
    min_peds: int = 2,
    name: str = "",
    stride: int = 1,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Cut one recording's annotations ``[L, 4]`` into windows (rules in the module docstring).

    ``stride`` (1 for ETH/UCY) keeps only windows starting at every ``stride``-th frame; the
    simulated-crowd dataset (:mod:`heronav.predict.sim_dataset`) uses it.
    """
    if stride < 1:
        raise ValueError(f"{name}: stride {stride}, expected >= 1")
    seq_len = obs_len + pred_len
    frames, frame_idx = np.unique(ann[:, 0], return_inverse=True)
    peds, ped_idx = np.unique(ann[:, 1], return_inverse=True)
    f, p = len(frames), len(peds)
    pos = np.full((f, p, 2), np.nan)
    present = np.zeros((f, p), bool)
    if np.any(np.bincount(frame_idx * p + ped_idx) > 1):
        raise ValueError(f"{name}: a pedestrian is annotated twice in the same frame")
    pos[frame_idx, ped_idx] = ann[:, 2:4]
    present[frame_idx, ped_idx] = True
    out: list[tuple[np.ndarray, np.ndarray]] = []
    if f < seq_len:
        return out
    # complete[s, j]: pedestrian j annotated at every frame of the window starting at s.
    csum = np.concatenate((np.zeros((1, p), np.int64), np.cumsum(present, axis=0)))
    complete = (csum[seq_len:] - csum[:-seq_len]) == seq_len
    for s in np.nonzero(complete.sum(axis=1) >= min_peds)[0]:
        if s % stride:
            continue
        cols = np.nonzero(complete[s])[0]
        traj = pos[s : s + seq_len, cols].transpose(1, 0, 2)  # [N, seq_len, 2]
        out.append((traj[:, :obs_len], traj[:, obs_len:]))
    return out


def load_split(
    scene: str,
    split: str,
    *,
    obs_len: int = 8,
    pred_len: int = 12,
    root: str | Path | None = None,
) -> TrajectoryWindows:
    """Windows of one leave-one-scene-out split (``split`` in train/val/test, held-out ``scene``).

    Args:
        scene: held-out scene, one of :data:`SCENES`.
        split: ``"train"``, ``"val"`` or ``"test"``.
        obs_len: observed steps (8).
        pred_len: predicted steps (12).
        root: folder of the ``*.txt.gz`` (or ``*.txt``) files; the vendored copy by default.
    """
    from heronav.predict.windows import TrajectoryWindows

    folder = Path(root) if root is not None else data_dir()
    windows: list[tuple[np.ndarray, np.ndarray]] = []
    for base in split_files(scene, split):
        path = folder / (base + ".gz")
        if not path.exists():
            path = folder / base
        if not path.exists():
            raise ValueError(f"ETH/UCY file {folder / base}[.gz] not found (split {scene}/{split})")
        ann = read_annotations(path)
        windows += windows_from_annotations(ann, obs_len=obs_len, pred_len=pred_len, name=str(path))
    return TrajectoryWindows.from_windows(windows, name=f"{scene}/{split}")
