"""Training sweeps: the same runs serially and on Ray (2 workers), a finished run skipped, and a
Ray worker killed mid-run (SIGKILL) retried to the same final checkpoint.

The serial reference runs in a fresh process (``heronav sweep`` as a subprocess), as the Ray
tasks do: a run repeats bit for bit from process to process, while this test process has
loaded Ray, whose libraries change the last digits of some float results (the same run in
the test process differed from every fresh process in the 8th digit of a loss).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import torch

from heronav.policies.graph_policy import GraphConfig
from heronav.policies.lookahead import load_checkpoint
from heronav.sim import crowd_preset
from heronav.train.config import ILConfig, PolicyTrainConfig, RLConfig
from heronav.train.sweep import FINISHED, format_status, plan, status, sweep
from heronav.train.trainer import read_log, resolve_device


def _configs(tmp_path, rl_episodes: int = 8) -> list[str]:
    env = crowd_preset(3).replace(action="discrete", max_steps=15)
    base = PolicyTrainConfig(
        env=env,
        il=ILConfig(episodes=4, updates=10),
        rl=RLConfig(
            episodes=rl_episodes,
            n_env=4,
            val_every=4,
            val_episodes=4,
            buffer=1000,
            batch_size=8,
            updates_per_step=0.2,
        ),  # fmt: skip
        threads=1,
    )
    hero = base.replace(hero={"map_source": "none"})
    rgl = base.replace(method="rgl", graph=GraphConfig(method="rgl"))
    paths = []
    for name, cfg in (("tiny-hero", hero), ("tiny-rgl", rgl)):
        p = tmp_path / f"{name}.yaml"
        cfg.to_yaml(p)
        paths.append(str(p))
    return paths


def _serial_cli(cfgs: list[str], seeds: list[int], out) -> None:
    cmd = [sys.executable, "-m", "heronav.cli", "sweep", "--config", *cfgs,
           "--seeds", *map(str, seeds), "--out", str(out)]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, timeout=600)


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    threads = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": threads})  # fmt: skip
    yield
    ray.shutdown()


@pytest.mark.slow
def test_ray_sweep_equals_the_serial_runs_and_skips_finished_ones(tmp_path, local_ray):
    cfgs = _configs(tmp_path)
    serial = plan(cfgs, [0, 1], tmp_path / "serial")
    on_ray = plan(cfgs, [0, 1], tmp_path / "ray")
    assert [r.name for r in serial] == [
        "tiny-hero-s0",
        "tiny-hero-s1",
        "tiny-rgl-s0",
        "tiny-rgl-s1",
    ]
    _serial_cli(cfgs, [0, 1], tmp_path / "serial")
    res_s = sweep(serial, echo=lambda *_: None)  # finished: read back, not trained again
    res_r = sweep(on_ray, backend="ray", workers=2, echo=lambda *_: None)
    for a, b in zip(serial, on_ray, strict=True):
        ra, rb = (
            read_log(tmp_path / "serial" / a.name, timing=False),
            read_log(tmp_path / "ray" / b.name, timing=False),
        )
        assert ra == rb and any(r["phase"] == "val" for r in ra)
    assert [r["best_sr"] for r in res_s] == [r["best_sr"] for r in res_r]
    # seeds differ: the two seeds of a config are different runs
    assert read_log(tmp_path / "serial" / "tiny-rgl-s0", timing=False) != read_log(
        tmp_path / "serial" / "tiny-rgl-s1", timing=False
    )
    view = status(on_ray)
    assert all(v["state"] == "finished" and v["episodes"] == v["of"] for v in view)
    assert "tiny-rgl-s1" in format_status(view)
    # a second call trains nothing: every run has finished.json
    stamp = (tmp_path / "ray" / "tiny-hero-s0" / "log.csv").stat().st_mtime_ns
    again = sweep(on_ray, backend="ray", workers=2, echo=lambda *_: None)
    assert again == res_r
    assert (tmp_path / "ray" / "tiny-hero-s0" / "log.csv").stat().st_mtime_ns == stamp


@pytest.mark.slow
def test_a_killed_ray_worker_is_retried_to_the_same_final_checkpoint(tmp_path, local_ray):
    cfg = _configs(tmp_path, rl_episodes=24)[:1]
    killed_run = plan(cfg, [0], tmp_path / "killed")
    run_dir = tmp_path / "killed" / "tiny-hero-s0"
    killed = []

    def killer():  # kill the worker once its run has a checkpoint (the end of imitation)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            pid, ck = run_dir / "worker.pid", run_dir / "resume" / "progress.json"
            if pid.is_file() and ck.is_file() and not (run_dir / FINISHED).exists():
                try:
                    os.kill(int(pid.read_text()), signal.SIGKILL)
                    killed.append(int(pid.read_text()))
                except (ProcessLookupError, ValueError):
                    continue
                return
            time.sleep(0.05)

    t = threading.Thread(target=killer)
    t.start()
    sweep(killed_run, backend="ray", workers=2, retries=2, echo=lambda *_: None)
    t.join()
    assert killed, "the worker was never killed (the run finished first)"
    assert int((run_dir / "worker.pid").read_text() if (run_dir / "worker.pid").exists()
               else -1) != killed[0]  # fmt: skip
    _serial_cli(cfg, [0], tmp_path / "straight")
    a, _, _ = load_checkpoint(run_dir / "last.pt")
    b, _, _ = load_checkpoint(tmp_path / "straight" / "tiny-hero-s0" / "last.pt")
    sa, sb = a.state_dict(), b.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert read_log(run_dir, timing=False) == read_log(
        tmp_path / "straight" / "tiny-hero-s0", timing=False
    )


def test_a_finished_run_is_skipped_and_the_view_reads_the_logs(tmp_path):
    cfgs = _configs(tmp_path)[1:]
    runs = plan(cfgs, [0], tmp_path / "runs")
    assert status(runs)[0]["state"] == "not started"
    first = sweep(runs, echo=lambda *_: None)
    d = tmp_path / "runs" / "tiny-rgl-s0"
    assert (d / FINISHED).is_file() and not (d / "worker.pid").exists()
    view = status(runs)[0]
    assert view["state"] == "finished" and view["episodes"] == view["of"] == 12
    stamp = (d / "log.csv").stat().st_mtime_ns
    assert sweep(runs, echo=lambda *_: None) == first
    assert (d / "log.csv").stat().st_mtime_ns == stamp


def test_device_setting():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="device: 'cuda'"):
            resolve_device("cuda")


def test_a_missing_config_fails_before_any_run(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nope\.yaml"):
        plan([str(tmp_path / "nope.yaml")], [0], tmp_path)
