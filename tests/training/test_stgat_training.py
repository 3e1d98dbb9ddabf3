"""training.stgat: a tiny ST-GAT training run on synthetic episodes writes every output and learns."""
import pytest
import torch

from stgat_hrl_ros.core.prediction import dataset as pdata
from stgat_hrl_ros.core.prediction.stgat import STGAT, STGATConfig, load_weights
from stgat_hrl_ros.training.stgat import evaluate_samples, train_predictor

torch.set_num_threads(1)


@pytest.mark.slow      # a training run
def test_tiny_training_run_loss_decreases(tmp_path):
    train = pdata.concat_samples(pdata.build_samples(pdata.synthetic_episode(s), stride=2) for s in range(6))
    val = pdata.concat_samples(pdata.build_samples(pdata.synthetic_episode(s), stride=4) for s in (8, 18))
    cfg = STGATConfig()
    torch.manual_seed(0)
    before, _ = evaluate_samples(STGAT(cfg), val, cfg)
    man = train_predictor(train, val, tmp_path / "w.pt", cfg=cfg, epochs=3, batch=32, steps_per_epoch=40,
                          progress=False, patience=10)
    hist = man["history"]
    assert hist[-1]["train_ade"] < hist[0]["train_ade"]
    assert man["metrics"]["val_ade_3s"] < before
    for ext in (".pt", ".json", ".csv", ".png", ".ckpt"):
        assert (tmp_path / ("w" + ext)).exists()
    m = load_weights(tmp_path / "w.pt")       # manifest beside it, sha256 checked
    assert m.cfg == cfg
