"""STGCN predictor cost: inference time per call for 5/10/20/50 pedestrians, training epoch time.

Run: ``python benchmarks/predictor.py [--threads 1] [--repeats 200] [--epochs 1]``.
Target (issue #5): under 1 ms per call for 20 pedestrians on one core. The constant-velocity
baseline is timed in the same run as a reference.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import torch


def _time(fn, repeats: int) -> float:
    for _ in range(10):
        fn()
    t = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - t) / repeats


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main() -> None:
    from heronav.predict.config import PredictorTrainConfig
    from heronav.predict.eth_ucy import load_split
    from heronav.predict.predictor import Predictor
    from heronav.predict.train import train

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=300)
    ap.add_argument("--epochs", type=int, default=1, help="epochs for the training timing")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {args.threads} thread(s), {_cpu_name()}")

    pred = Predictor.load()
    n_params = sum(p.numel() for p in pred.model.parameters())
    print(f"model: {n_params} parameters (default weights, step {pred.dt_s} s)")
    rng = np.random.default_rng(0)
    print(f"{'peds':>5} {'predict (ms)':>13} {'sample x20 (ms)':>16} {'const. vel. (ms)':>17}")
    for n in (5, 10, 20, 50):
        start = rng.uniform(-3, 3, (n, 1, 2))
        hist = (start + rng.normal(0, 0.4, (n, 1, 2)) * np.arange(8)[None, :, None]).astype(
            np.float32
        )
        t_pred = _time(lambda h=hist: pred.predict(h), args.repeats)
        t_samp = _time(lambda h=hist: pred.sample(h, 20, rng), args.repeats)
        t_cv = _time(
            lambda h=hist: h[:, -1:] + (h[:, -1:] - h[:, -2:-1]) * np.arange(1, 13)[:, None],
            args.repeats,
        )
        print(f"{n:5d} {t_pred * 1e3:13.3f} {t_samp * 1e3:16.3f} {t_cv * 1e3:17.4f}")

    import tempfile

    tr = load_split("zara1", "train")
    cfg = PredictorTrainConfig(epochs=args.epochs, num_threads=args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        hist = train(tr, None, cfg, tmp, progress=False)
        total = time.perf_counter() - t
    print(
        f"training: {len(tr)} windows ({tr.num_pedestrians} pedestrian-windows, zara1 split), "
        f"{hist['train_s']:.2f} s per epoch (last epoch), {total:.2f} s total for "
        f"{args.epochs} epoch(s) incl. setup"
    )


if __name__ == "__main__":
    main()
