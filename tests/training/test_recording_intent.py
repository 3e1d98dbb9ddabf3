"""Episode recordings name the intent their objects' turn_signal carries (training/recording.py)."""
import numpy as np

from stgat_hrl_ros.core.types import OBJ
from stgat_hrl_ros.training.recording import episode_intent, record_episode


def test_recording_meta_names_intent_and_signal_parameters():
    sig = record_episode("fiveway", 100_003, max_steps=15, signal={"never_signal_share": 0.25})
    assert sig["meta"]["intent"] == "signal" and episode_intent(sig["meta"]) == "signal"
    assert sig["meta"]["signal"] == {"distance_m": 30.0, "never_share": 0.25, "wrong_share": 0.0}
    ora = record_episode("fiveway", 100_003, max_steps=15, intent="oracle")
    assert ora["meta"]["intent"] == "oracle" and "signal" not in ora["meta"]
    none = record_episode("fiveway", 100_003, max_steps=15, intent="none")
    p = OBJ["turn_signal"]
    kin = [c for c in range(len(OBJ)) if c != p]
    # the same traffic, only the field differs
    assert np.array_equal(np.nan_to_num(sig["obj"][..., kin]), np.nan_to_num(ora["obj"][..., kin]))
    assert np.nanmax(np.abs(none["obj"][..., p])) == 0 and np.nanmax(np.abs(ora["obj"][..., p])) == 1
    assert episode_intent({}) == "oracle"   # files from before signals carried the route's turn
