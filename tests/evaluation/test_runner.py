"""evaluation.runner and drivers.registry: the time limit, the front camera's FOV and the policy
options (other weight files, c_t, the risk module's predictor) reach the drivers, are refused where
they do not apply (naming the option) and are recorded."""
import pytest

from stgat_hrl_ros.evaluation.records import format_table, policy_variant


def test_time_limit_is_applied_and_recorded():
    from stgat_hrl_ros.evaluation.runner import evaluate

    rec = evaluate("fiveway", "idm", 1, 100047, progress=False, time_limit_s=3.0)
    d = rec["episodes_detail"][0]
    assert (d["outcome"], d["sim_time_s"], d["steps"]) == ("timeout", 3.0, 30)
    assert rec["time_limit_s"] == 3.0


def test_cli_refuses_a_non_positive_time_limit(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "evaluate", "--scenario", "fiveway", "--policy", "idm",
                        "--episodes", "1", "--time-limit-s", "0", "--json", str(tmp_path / "x.json")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "--time-limit-s must be > 0 s" in r.stderr
    r = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "evaluate", "--scenario", "fiveway", "--policy", "idm",
                        "--episodes", "1", "--sensor", "surround", "--fov-deg", "120", "--json", str(tmp_path / "x.json")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "--fov-deg must be in (0, 360] with --sensor front" in r.stderr


def test_cli_refuses_bad_input_before_the_run_naming_it(tmp_path):
    """An output path it cannot write, a negative count, a weights file that is not one: a message
    naming the problem, before any episode (the record would be lost at the end), no traceback."""
    import subprocess
    import sys

    base = [sys.executable, "-m", "stgat_hrl_ros", "evaluate", "--scenario", "fiveway", "--episodes", "1"]
    (tmp_path / "f").write_text("")
    bad = {"--json: ": ["--policy", "idm", "--json", str(tmp_path / "f" / "x.json")],
           "--vehicles must be >= 0": ["--policy", "idm", "--vehicles", "-1", "--json", str(tmp_path / "x.json")],
           "stgat-hrl evaluate: ": ["--policy", "gat-hrl", "--controller-weights", str(tmp_path / "f"),
                                    "--json", str(tmp_path / "x.json")]}
    for want, args in bad.items():
        r = subprocess.run(base + args, capture_output=True, text=True, timeout=120)
        assert r.returncode != 0 and want in r.stderr and "Traceback" not in r.stderr, (args, r.stderr[-2000:])
        assert not (tmp_path / "x.json").exists()


def test_evaluate_raises_an_input_error_before_any_episode():
    from stgat_hrl_ros.evaluation.runner import EvaluationInputError, evaluate

    for kw in ({"vehicles": -1}, {"workers": 0}, {"controller_weights": "/nonexistent.pt"}):
        with pytest.raises(EvaluationInputError):
            evaluate("fiveway", "gat-hrl" if "controller_weights" in kw else "idm", 1, 100000, progress=False, **kw)


@pytest.mark.slow      # a gat-hrl evaluation and three CLI runs
def test_other_weights_are_recorded_with_their_sha256_and_refused_where_they_do_not_apply(tmp_path):
    import subprocess
    import sys

    from stgat_hrl_ros.core.files import sha256_file
    from stgat_hrl_ros.drivers.learned import default_weights
    from stgat_hrl_ros.evaluation.runner import evaluate

    p = default_weights("planner", "stgat", "fiveway")
    rec = evaluate("fiveway", "gat-hrl", 1, 100001, progress=False, planner_weights=str(p))
    assert rec["planner_weights"] == {"path": str(p), "sha256": sha256_file(p)}
    assert "gat-hrl*" in format_table([rec])
    base = [sys.executable, "-m", "stgat_hrl_ros", "evaluate", "--scenario", "fiveway", "--episodes", "1",
            "--json", str(tmp_path / "x.json")]
    r = subprocess.run(base + ["--policy", "idm", "--planner-weights", str(p)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode != 0 and "not 'idm'" in r.stderr
    r = subprocess.run(base + ["--policy", "gat-hrl", "--controller-weights", str(tmp_path / "none.pt")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "none.pt" in r.stderr and not (tmp_path / "x.json").exists()
    r = subprocess.run(base + ["--policy", "gat-hrl", "--graph", "--planner-weights", str(p)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "in-process only" in r.stderr


def test_fov_reaches_every_policy_and_is_recorded():
    """--fov-deg: the front camera's width reaches each driver's sensor rig, is refused when bad
    or with the surround sensor, and an evaluation records it (the table shows it)."""
    from stgat_hrl_ros.drivers.registry import make_driver
    from stgat_hrl_ros.evaluation.runner import evaluate

    assert make_driver("idm", fov_deg=150).sensor.fov_deg == 150
    assert make_driver("fsm-ttc", fov_deg=150).sensor.fov_deg == 150
    for name in ("classical", "gat-hrl", "hrl-mlp", "flat-sac", "gat-hrl-noaeb"):
        assert make_driver(name, scenario="fiveway", fov_deg=150).perception.rig.fov_deg == 150, name
    assert make_driver("classical").perception.rig.fov_deg == 90       # the paper's camera by default
    with pytest.raises(ValueError, match="fov_deg"):
        make_driver("idm", fov_deg=0.0)
    rec = evaluate("fiveway", "idm", 1, 100047, progress=False, time_limit_s=2.0, fov_deg=120.0)
    assert rec["fov_deg"] == 120.0 and "front120" in format_table([rec])
    assert "fov_deg" not in evaluate("fiveway", "idm", 1, 100047, progress=False, time_limit_s=2.0)
    with pytest.raises(ValueError, match="front camera"):
        evaluate("fiveway", "idm", 1, 100047, progress=False, sensor="surround", fov_deg=120.0)


@pytest.mark.parametrize("option,value,policy", [
    ("flat_weights", "x.pt", "gat-hrl"), ("stgat_weights", "x.pt", "hrl-mlp"), ("context", "mlp", "hrl-mlp"),
    ("context", "none", "flat-sac"), ("risk_prediction", "cv", "classical"), ("planner_weights", "x.pt", "flat-sac"),
    ("controller_weights", "x.pt", "idm"), ("risk_prediction", "cv", "fsm-ttc"), ("risk_response", True, "classical")])
def test_policy_options_are_refused_where_they_do_not_apply_naming_the_option(option, value, policy):
    from stgat_hrl_ros.drivers.registry import OPTION_POLICIES, make_driver

    assert policy not in OPTION_POLICIES[option]
    with pytest.raises(ValueError, match=f"{option} applies to .*not '{policy}'"):
        make_driver(policy, scenario="fiveway", **{option: value})


def test_policy_option_values_are_checked():
    from stgat_hrl_ros.drivers.registry import make_driver

    with pytest.raises(ValueError, match="context must be one of"):
        make_driver("gat-hrl", context="gnn")
    with pytest.raises(ValueError, match="risk_prediction must be one of"):
        make_driver("hrl-mlp", risk_prediction="oracle")
    with pytest.raises(ValueError, match="unknown policy"):
        make_driver("gat-hrl-v2")


def test_policy_options_reach_the_drivers():
    from stgat_hrl_ros.config import WEIGHTS_DIR
    from stgat_hrl_ros.core.files import sha256_file
    from stgat_hrl_ros.drivers.learned import default_weights
    from stgat_hrl_ros.drivers.registry import make_driver

    flat = default_weights("flat", "mlp", "fiveway")
    assert make_driver("flat-sac", scenario="fiveway", flat_weights=str(flat)).net.sha256 == sha256_file(flat)
    for policy in ("gat-hrl", "gat-hrl-noaeb", "hrl-mlp"):
        drv = make_driver(policy, scenario="fiveway", risk_prediction="ctrv")
        assert drv.risk_prediction_kind == "ctrv" and drv.risk_prediction.kind == "ctrv", policy
    assert make_driver("hrl-mlp", scenario="fiveway").risk_prediction is None     # its own (cv) by default
    ctx = WEIGHTS_DIR / "hrl_stgat_context.pt"
    assert make_driver("gat-hrl", scenario="fiveway", stgat_weights=str(ctx)).stgat_weights == ctx
    drv = make_driver("gat-hrl-noaeb", scenario="fiveway", context="mlp")
    assert (drv.context, drv.controller.p.aeb_time) == ("mlp", 0.0)
    for policy in ("gat-hrl", "gat-hrl-noaeb", "gat-hrl-mapless", "hrl-mlp"):     # the risk-constrained response
        assert make_driver(policy, scenario="fiveway", risk_response=True).risk.guard is not None, policy
        assert make_driver(policy, scenario="fiveway").risk.guard is None, policy


@pytest.mark.slow      # one short stressed gat-hrl episode, twice
def test_a_record_names_its_episodes_exactly():
    """spec_from_record gives back the EpisodeSpec evaluate ran (options, stresses, limits): the
    replay of a record's episode (stgat-hrl collisions) is that episode."""
    import dataclasses

    from stgat_hrl_ros.drivers.registry import YIELD_GATE_DEFAULT
    from stgat_hrl_ros.evaluation.runner import evaluate, run_episode, spec_from_record

    rec = evaluate("fiveway", "gat-hrl", 1, 50007, progress=False, time_limit_s=9.0, risk_response=True,
                   stress={"speeders": 0.5, "noise": 0.3})
    spec = spec_from_record(rec, 50007)
    assert dict(spec.options) == {"risk_response": True, "aeb_hold": "queue", "pass_blocked": True,
                                  "yield_gate": YIELD_GATE_DEFAULT}
    assert rec["aeb_hold"] == "queue"                     # the response's hold, recorded as given
    assert dict(spec.stress) == {"speeders": 0.5, "noise": 0.3} and spec.time_limit_s == 9.0
    assert run_episode(spec) == rec["episodes_detail"][0]
    other = run_episode(dataclasses.replace(spec, stress=(("speeders", 0.5),)))
    assert other != rec["episodes_detail"][0]      # the noise stress is part of what is replayed


@pytest.mark.slow      # two evaluations and three CLI runs
def test_evaluate_records_the_policy_options_and_the_cli_exposes_them(tmp_path):
    import json
    import subprocess
    import sys

    from stgat_hrl_ros.core.files import sha256_file
    from stgat_hrl_ros.drivers.learned import default_weights
    from stgat_hrl_ros.evaluation.runner import evaluate

    flat = default_weights("flat", "mlp", "fiveway")
    rec = evaluate("fiveway", "flat-sac", 1, 100047, progress=False, time_limit_s=1.0, flat_weights=str(flat))
    assert rec["flat_weights"] == {"path": str(flat), "sha256": sha256_file(flat)}
    assert "flat-sac*" in format_table([rec])
    rec = evaluate("fiveway", "hrl-mlp", 1, 100047, progress=False, time_limit_s=1.0, risk_prediction="ctrv")
    assert rec["risk_prediction"] == "ctrv" and "hrl-mlp*" in format_table([rec])
    rec = evaluate("fiveway", "gat-hrl", 1, 100047, progress=False, time_limit_s=1.0, aeb_hold="queue")
    assert rec["aeb_hold"] == "queue" and "gat-hrl*" in format_table([rec])
    assert policy_variant(rec) == (False, ["aeb_hold=queue"]) and rec["yield_gate"] is False
    rec = evaluate("fiveway", "gat-hrl", 1, 100047, progress=False, time_limit_s=1.0, yield_gate=True)
    assert rec["yield_gate"] is True and policy_variant(rec) == (False, ["yield_gate=on"])
    assert "yield_gate" not in evaluate("fiveway", "classical", 1, 100047, progress=False, time_limit_s=1.0)
    base = [sys.executable, "-m", "stgat_hrl_ros", "evaluate", "--scenario", "fiveway", "--episodes", "1",
            "--time-limit-s", "1", "--json", str(tmp_path / "x.json")]
    r = subprocess.run(base + ["--policy", "idm", "--flat-weights", str(flat)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode != 0 and "flat_weights applies to flat-sac, not 'idm'" in r.stderr
    r = subprocess.run(base + ["--policy", "gat-hrl", "--graph", "--context", "mlp"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode != 0 and "--context: in-process only" in r.stderr
    r = subprocess.run(base + ["--policy", "gat-hrl", "--graph", "--stgat-weights", "x.pt"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode != 0 and "--stgat-weights: in-process only (the graph takes --risk-response, --aeb-hold" \
        in r.stderr
    r = subprocess.run(base + ["--policy", "gat-hrl-noaeb", "--risk-prediction", "cv"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "x.json").read_text())["risk_prediction"] == "cv"


@pytest.mark.slow      # two short gat-hrl evaluations
def test_local_worker_processes_give_the_single_process_record(tmp_path):
    """--workers 2 runs the episodes in fresh (spawned) processes: forked from a process that had
    run torch they could hang at their first tensor operation. The record equals --workers 1's,
    episode for episode: every episode computes on one thread wherever it runs (scaleout.one_thread;
    on two threads seed 50000 ends 0.2 s later)."""
    import json
    import subprocess
    import sys

    from stgat_hrl_ros.evaluation.runner import evaluate

    out = tmp_path / "w2.json"
    import torch

    torch.set_num_threads(2)          # what this process would compute with, left alone on 2 cores
    p = subprocess.run([sys.executable, "-m", "stgat_hrl_ros", "evaluate", "--scenario", "roundabout", "--policy",
                        "gat-hrl", "--episodes", "2", "--seed-start", "50000", "--workers", "2",
                        "--json", str(out)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    one = evaluate("roundabout", "gat-hrl", 2, 50000, progress=False)
    assert json.loads(out.read_text())["episodes_detail"] == one["episodes_detail"]


def test_a_record_from_before_an_option_existed_replays_without_it():
    """spec_from_record: a record that does not name the pass or the yield gate was written before
    evaluate recorded them, and drove without them, whatever their defaults are now."""
    from stgat_hrl_ros.evaluation.runner import spec_from_record

    for policy, options in (("gat-hrl", {"pass_blocked": False, "yield_gate": False}),
                            ("classical", {"pass_blocked": False}), ("idm", {})):
        rec = {"scenario": "fiveway", "policy": policy, "sensor": "front"}
        assert dict(spec_from_record(rec, 100000).options) == options, policy
    rec = {"scenario": "fiveway", "policy": "classical", "sensor": "front", "pass_blocked": True}
    assert dict(spec_from_record(rec, 100000).options) == {"pass_blocked": True}     # as recorded
