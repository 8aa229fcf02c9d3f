"""Kill and resume: ``heronav train`` killed by SIGKILL (a real subprocess) at three moments, one
of them inside a checkpoint write, then continued with ``--resume``, ends exactly as the
uninterrupted run: the same log rows and the same final weights."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from heronav.policies.lookahead import load_checkpoint
from heronav.sim import crowd_preset
from heronav.train.config import ILConfig, PolicyTrainConfig, RLConfig
from heronav.train.trainer import read_log


def _config(path) -> None:
    env = crowd_preset(3).replace(action="discrete", max_steps=15)
    PolicyTrainConfig(
        env=env,
        hero={"map_source": "none"},
        il=ILConfig(episodes=8, updates=20),
        rl=RLConfig(
            episodes=24,
            n_env=4,
            val_every=4,
            val_episodes=4,
            buffer=20_000,
            batch_size=8,
            updates_per_step=0.2,
        ),  # fmt: skip
        threads=1,
    ).to_yaml(path)


def _train(cfg, out, *extra) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "heronav.cli", "train", "--config", str(cfg), "--out", str(out),
           "--no-progress", *extra]  # fmt: skip
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _kill_when(proc: subprocess.Popen, ready, timeout_s: float = 300) -> bool:
    """SIGKILL ``proc`` as soon as ``ready()`` holds; False if it exited first."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return False
        if ready():
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
            return True
        time.sleep(0.0005)
    proc.kill()
    raise AssertionError("the run neither reached the kill point nor ended")


@pytest.mark.slow
def test_train_killed_three_times_resumes_to_the_uninterrupted_run(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    _config(cfg)
    ref = tmp_path / "ref"
    p = _train(cfg, ref)
    assert p.wait(timeout=600) == 0, p.stderr.read().decode()
    # Three kill points: (1) during imitation, before any checkpoint; (2) inside a checkpoint
    # write (the resume.tmp directory exists, the switch has not happened); (3) in RL, after
    # the first validation's checkpoint.
    points = {
        "before any checkpoint": lambda d: (d / "log.csv").is_file(),
        "inside a checkpoint write": lambda d: (d / "resume.tmp").is_dir(),
        "after a validation": lambda d: (d / "checkpoints").is_dir(),
    }
    for i, (what, ready) in enumerate(points.items()):
        run = tmp_path / f"killed{i}"
        killed = _kill_when(_train(cfg, run), lambda run=run, ready=ready: ready(run))
        assert killed, f"{what}: the run ended before the kill point"
        p = _train(cfg, run, "--resume")
        assert p.wait(timeout=600) == 0, (what, p.stderr.read().decode())
        assert read_log(run, timing=False) == read_log(ref, timing=False), what
        a, _, _ = load_checkpoint(run / "last.pt")
        b, _, _ = load_checkpoint(ref / "last.pt")
        sa, sb = a.state_dict(), b.state_dict()
        assert all(torch.equal(sa[k], sb[k]) for k in sa), what
        assert not (run / "resume.tmp").exists()
