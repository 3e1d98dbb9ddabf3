"""`stgat-hrl collect / train-predictor / predict-eval / bench predictor` end to end (synthetic
episodes, so no simulator is needed)."""
import json

import pytest

from stgat_hrl_ros.cli.main import build_parser, main


def test_subcommands_registered():
    from stgat_hrl_ros.cli import predictor_tools as pt

    p = build_parser()
    for argv, func in ((["collect", "--scenario", "roundabout", "--episodes", "1", "--out", "x"], pt.cmd_collect),
                       (["train-predictor", "--data", "d", "--out", "w.pt"], pt.cmd_train),
                       (["predict-eval", "--scenario", "fiveway", "--episodes", "2", "--json", "r.json"],
                        pt.cmd_predict_eval),
                       (["collect", "--scenario", "fiveway", "--episodes", "1", "--out", "x", "--intent", "oracle"],
                        pt.cmd_collect),
                       (["predict-eval", "--scenario", "fiveway", "--episodes", "2", "--json", "r.json", "--intent",
                         "none", "--never-signal-share", "0.2"], pt.cmd_predict_eval),
                       (["bench", "predictor"], pt.cmd_bench)):
        args = p.parse_args(argv)
        assert args.func is func, argv
    args = p.parse_args(["predict-eval", "--scenario", "fiveway", "--episodes", "2", "--json", "r.json", "--intent",
                         "none", "--never-signal-share", "0.2"])
    assert (args.intent, pt._signal_kwargs(args)) == ("none", {"never_signal_share": 0.2})
    for bad in (["collect", "--scenario", "fivway", "--episodes", "1", "--out", "x"],
                ["predict-eval", "--scenario", "fiveway", "--episodes", "2", "--json", "r.json", "--policy", "gat_hrl"]):
        with pytest.raises(SystemExit):
            p.parse_args(bad)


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


def test_bench_predictor_prints_table(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "predictor", "--agents", "8", "16", "--reps", "5", "--json", str(out)]) == 0
    rows = [ln.split() for ln in capsys.readouterr().out.splitlines() if ln.split()[:1] in (["8"], ["16"])]
    assert [r[0] for r in rows] == ["8", "16"]                      # one row per agent count asked for
    res = json.loads(out.read_text())
    assert set(res) == {"8", "16"}
    for r in res.values():
        assert all(r[k] > 0 for k in ("stgat_ms", "stgat_min_ms", "reference_ms", "cv_ms"))
        assert r["stgat_min_ms"] <= r["stgat_ms"]
