"""`stgat-hrl collect / train-predictor / predict-eval / bench predictor` end to end (synthetic
episodes, so no simulator is needed)."""
import json

import pytest

from stgat_hrl_ros.cli.main import build_parser, main


def test_subcommands_registered():
    p = build_parser()
    for argv in (["collect", "--scenario", "roundabout", "--episodes", "1", "--out", "x"],
                 ["train-predictor", "--data", "d", "--out", "w.pt"],
                 ["predict-eval", "--scenario", "fiveway", "--episodes", "2", "--json", "r.json"],
                 ["collect", "--scenario", "fiveway", "--episodes", "1", "--out", "x", "--intent", "oracle"],
                 ["predict-eval", "--scenario", "fiveway", "--episodes", "2", "--json", "r.json", "--intent", "none",
                  "--never-signal-share", "0.2"],
                 ["bench", "predictor"]):
        assert callable(p.parse_args(argv).func)


@pytest.mark.slow      # a training run (collect, train-predictor, predict-eval)
def test_collect_train_eval_end_to_end(tmp_path, capsys):
    data, w = tmp_path / "data", tmp_path / "w" / "m.pt"
    # split by seed range: train < 50000 <= val < 100000 <= test
    for n, start in ((8, 0), (1, 50000), (1, 100000)):
        assert main(["collect", "--scenario", "synthetic", "--episodes", str(n), "--seed-start", str(start),
                     "--out", str(data)]) == 0
    assert {p.name for p in data.iterdir()} == {"train", "val", "test"}
    assert [p.name for p in (data / "test").iterdir()] == ["synthetic_s100000.npz"]
    assert main(["train-predictor", "--data", str(data), "--out", str(w), "--epochs", "2",
                 "--steps-per-epoch", "20", "--batch", "16", "--stride", "3"]) == 0
    man = json.loads(w.with_suffix(".json").read_text())
    assert man["data"]["seeds"]["val"]["synthetic"] == [50000]
    assert set(man["metrics"]) >= {"val_ade_3s", "val_fde_3s", "epochs_run"}
    out = tmp_path / "eval.json"
    # seeds that were used in training are refused
    with pytest.raises(SystemExit, match="training"):
        main(["predict-eval", "--scenario", "synthetic", "--episodes", "2", "--seed-start", "0",
              "--json", str(out), "--weights", str(w)])
    assert main(["predict-eval", "--scenario", "synthetic", "--episodes", "2", "--seed-start", "500",
                 "--json", str(out), "--weights", str(w), "--stride", "4"]) == 0
    res = json.loads(out.read_text())
    for name in ("stgat", "cv", "ctrv"):
        assert set(res[name]) == {f"{k}_{h}s" for k in ("ade", "fde") for h in (1, 2, 3)}
    assert res["inference"]["mean_ms"] > 0
    assert res["seeds"] == [500, 501]


def test_bench_predictor_prints_table(capsys):
    assert main(["bench", "predictor", "--agents", "8", "16", "--reps", "5"]) == 0
    txt = capsys.readouterr().out
    assert "agents" in txt and "stgat ms" in txt
