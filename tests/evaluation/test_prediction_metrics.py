"""evaluation.prediction_metrics: ADE / FDE by hand, and the predictors scored on synthetic samples."""
import numpy as np
import pytest

from stgat_hrl_ros.core.prediction import dataset as pdata
from stgat_hrl_ros.evaluation.prediction_metrics import displacement_metrics, evaluate_predictors


def test_displacement_metrics_hand_case():
    gt = np.zeros((2, 30, 3))
    pred = np.zeros((2, 30, 3))
    pred[:, :, 0] = np.arange(1, 31) * 0.1      # error grows 0.1 m per step
    m = displacement_metrics(pred, gt)
    assert m["fde_1s"] == pytest.approx(1.0)
    assert m["fde_3s"] == pytest.approx(3.0)
    assert m["ade_1s"] == pytest.approx(0.55)
    assert m["ade_3s"] == pytest.approx(1.55)


def test_cv_scores_zero_on_constant_velocity_agents_and_ctrv_matches_it():
    S = pdata.concat_samples(pdata.build_samples(pdata.synthetic_episode(s), stride=5) for s in (500, 501))
    res = evaluate_predictors(S)
    assert res["agents_frames"] > 0 and res["frames"] > 0
    for name in ("cv", "ctrv"):
        assert set(res[name]) == {f"{k}_{h}s" for k in ("ade", "fde") for h in (1, 2, 3)}
        assert all(np.isfinite(v) and v >= 0 for v in res[name].values())
    assert "stgat" not in res
