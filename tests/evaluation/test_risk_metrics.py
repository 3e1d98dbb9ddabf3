"""evaluation.risk_metrics: the detector metrics behind `stgat-hrl risk-eval` and the protocol on a
synthetic rear-end collision."""
import numpy as np
import pytest

from stgat_hrl_ros.core.risk import RiskParams


def test_future_event_labels_window():
    from stgat_hrl_ros.evaluation.risk_metrics import future_event_labels

    ev = np.zeros(10, bool)
    ev[6] = True
    # frame k is positive when the event is at k+1..k+3
    assert future_event_labels(ev, 3).tolist() == [0, 0, 0, 1, 1, 1, 0, 0, 0, 0]
    with pytest.raises(ValueError, match="window"):
        future_event_labels(ev, 0)


def test_detection_counts_and_average_precision():
    from stgat_hrl_ros.evaluation.risk_metrics import average_precision, detection_counts

    scores = np.array([0.0, 0.02, 0.2, 0.5, 0.0, 0.1])
    labels = np.array([0, 0, 1, 1, 1, 0], bool)
    d = detection_counts(scores, labels, 0.1)
    assert (d["tp"], d["fp"], d["fn"], d["tn"]) == (2, 1, 1, 2)
    assert d["precision"] == pytest.approx(2 / 3) and d["recall"] == pytest.approx(2 / 3)
    z = detection_counts(scores, labels, 0.0)              # threshold 0 = any predicted overlap
    assert z["tp"] == 2 and z["fp"] == 2
    assert np.isnan(detection_counts(scores, labels, 0.9)["precision"])
    # ranking 0.5(+) 0.2(+) 0.1(-) 0.02(-): AP = 1/3 + 1/3 = 2/3 (one positive never fires)
    assert average_precision(scores, labels) == pytest.approx(2 / 3)


def _synthetic_rear_end_log():
    """Ego at 10 m/s towards a car stopped 40 m ahead; the log ends with the collision."""
    from stgat_hrl_ros.evaluation.risk_metrics import EpisodeLog
    from stgat_hrl_ros.core.types import EGO, EGO_FIELDS, OBJ, OBJ_FIELDS

    K = 37                                         # gap 40 - 10*t hits the 4.5 m box length at t = 3.55 s
    t = 0.1 * np.arange(K)
    ego = np.zeros((K, len(EGO_FIELDS)))
    ego[:, EGO["x"]], ego[:, EGO["vx"]], ego[:, EGO["speed"]] = 10 * t, 10.0, 10.0
    ego[:, EGO["length"]], ego[:, EGO["width"]] = 4.5, 1.9
    car = np.zeros(len(OBJ_FIELDS))
    car[OBJ["id"]], car[OBJ["x"]], car[OBJ["length"]], car[OBJ["width"]] = 4, 40.0, 4.5, 1.9
    far = car.copy()
    far[OBJ["id"]], far[OBJ["y"]] = 9, 30.0       # never near
    return EpisodeLog(seed=0, outcome="collision", t=t, ego=ego, objects=[np.stack([car, far])] * K)


def test_risk_eval_pipeline_on_a_synthetic_rear_end():
    from stgat_hrl_ros.evaluation.risk_metrics import episode_scores, future_event_labels, near_miss_events

    log = _synthetic_rear_end_log()
    ev = near_miss_events(log, 1.0)
    # box gap 40 - 10 t - 4.5 < 1 m from t > 3.45 s (frame 35), and the last (collision) frame
    assert np.nonzero(ev)[0].tolist() == [35, 36]
    labels = future_event_labels(ev, 20)
    assert np.nonzero(labels)[0].tolist() == list(range(15, 36))
    sc = episode_scores(log, ("cv", "oracle"), "front", 20, RiskParams())
    for name in ("cv", "oracle"):
        fired = np.nonzero(sc[name] > 0)[0]
        # overlap predicted within 2 s once the centre gap <= 20 m + box length: t >= 1.55 s
        assert fired.min() == 16, (name, fired)
        assert np.all(np.diff(sc[name][16:-1]) > 0)   # risk grows as the distance shrinks
