"""training/safety_critic.py: the realised discounted cost and the check of a controller's shipped critics."""
import numpy as np
import pytest

from stgat_hrl_ros.core.weights import WeightsError
from stgat_hrl_ros.training.safety_critic import critic_check, discounted_to_go, training_hinge_activity


def test_discounted_to_go():
    np.testing.assert_allclose(discounted_to_go([0.0, 1.0, 0.5], 0.5), [0.625, 1.25, 0.5])
    assert discounted_to_go([], 0.9).shape == (0,)


@pytest.mark.slow
def test_critic_check_of_a_trained_controller(tmp_path):
    from stgat_hrl_ros.training.loop import train

    out = tmp_path / "ctrl"
    man = train("controller", "fiveway", 60, str(out), config="smoke", progress=False)
    w = out / "weights" / man["file"]
    rec = critic_check(w, episodes=2, scenarios=["fiveway"], run_dir=out)
    assert rec["frames"] == sum(e["frames"] for e in rec["episodes_detail"]) > 0
    assert rec["d"] == 0.5 and rec["gamma"] == pytest.approx(0.98)
    assert 0.0 <= rec["hinge_active_eval"] <= 1.0 and sum(rec["outcomes"].values()) == 2
    assert sum(b["frames"] for b in rec["calibration"]) >= rec["frames"]
    assert rec["training_hinge"] == training_hinge_activity(out) and rec["training_hinge"]["logged_updates"] > 0
    # the planner has no safety critic: refused, naming why
    pman = train("planner", "fiveway", 10, str(tmp_path / "plan"), config="smoke", progress=False,
                 overrides={"demo_steps": 20, "eval_every": 1000})
    with pytest.raises(WeightsError, match="not a controller"):
        critic_check(tmp_path / "plan" / "weights" / pman["file"], episodes=1)
