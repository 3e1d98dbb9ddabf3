"""predict-eval runs on the intent it is given and refuses a cache recorded with another."""
import pytest

from stgat_hrl_ros.evaluation.prediction_metrics import predict_eval


def test_predict_eval_records_intent_and_checks_the_cache(tmp_path):
    res = predict_eval("fiveway", 1, 100_001, stride=6, data_cache=tmp_path, intent="none")
    assert res["intent"] == "none" and "signal" not in res
    assert predict_eval("fiveway", 1, 100_001, stride=6, data_cache=tmp_path, intent="none")["stgat"] == res["stgat"]
    with pytest.raises(ValueError, match="recorded with intent 'none'"):
        predict_eval("fiveway", 1, 100_001, stride=6, data_cache=tmp_path, intent="signal")
