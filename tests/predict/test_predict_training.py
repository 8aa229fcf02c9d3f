import json

import numpy as np
import pytest
import torch

from heronav.predict.config import PredictorTrainConfig, STGCNConfig
from heronav.predict.eth_ucy import load_split
from heronav.predict.predictor import Predictor
from heronav.predict.train import load_weights, train
from heronav.predict.windows import TrajectoryWindows

SMALL = STGCNConfig(hidden=8, head_hidden=16, tcn_dilations=(1, 2))


def _subset(d: TrajectoryWindows, n: int) -> TrajectoryWindows:
    return TrajectoryWindows.from_windows([d.window(i) for i in range(n)], name=d.name)


@pytest.fixture(scope="module")
def data():
    return _subset(load_split("hotel", "val"), 120), _subset(load_split("hotel", "test"), 40)


def test_tiny_training_lowers_loss_and_checkpoint_reloads(tmp_path, data):
    tr, va = data
    cfg = PredictorTrainConfig(epochs=4, batch_windows=16, lr=3e-3, model=SMALL)
    train(tr, va, cfg, tmp_path, progress=False)
    ck = torch.load(tmp_path / "last.pt", weights_only=True)
    hist = ck["history"]
    assert ck["epoch"] == 4 and len(hist) == 4
    assert hist[-1]["train_nll"] < hist[0]["train_nll"] - 0.5
    model = load_weights(tmp_path / "best.pt")
    assert model.config == SMALL
    pred = Predictor(model).predict(va.window(0)[0])
    assert pred.shape == (len(va.window(0)[0]), 12, 2) and np.isfinite(pred).all()


def test_resume_equals_uninterrupted_run(tmp_path, data):
    tr, va = data
    cfg = PredictorTrainConfig(epochs=3, batch_windows=16, model=SMALL)
    train(tr, va, cfg, tmp_path / "full", progress=False)
    train(tr, va, cfg, tmp_path / "part", progress=False, stop_after=2)  # "interrupted"
    assert torch.load(tmp_path / "part" / "last.pt", weights_only=True)["epoch"] == 2
    train(tr, va, cfg, tmp_path / "part", progress=False)
    a = torch.load(tmp_path / "full" / "last.pt", weights_only=True)
    b = torch.load(tmp_path / "part" / "last.pt", weights_only=True)
    assert b["epoch"] == 3
    for k in a["model"]:
        assert torch.equal(a["model"][k], b["model"][k]), k
    assert a["history"][-1]["val_ade"] == b["history"][-1]["val_ade"]
    log = (tmp_path / "part" / "log.jsonl").read_text().splitlines()
    assert [json.loads(line)["epoch"] for line in log] == [1, 2, 3]


def test_changed_config_in_run_folder_raises(tmp_path, data):
    tr, va = data
    train(tr, None, PredictorTrainConfig(epochs=1, model=SMALL), tmp_path, progress=False)
    with pytest.raises(ValueError, match="different config"):
        train(
            tr, None, PredictorTrainConfig(epochs=1, lr=0.1, model=SMALL), tmp_path, progress=False
        )
