"""evaluation/parity.py: the comparison an in-process run is held against, and the in-process
reference itself (its digests are bit-identical for a seed driven twice in one process)."""
from stgat_hrl_ros.evaluation.parity import compare, in_process

REF = [{"seed": 1, "outcome": "success", "sim_time_s": 12.3, "steps": 123, "command_sha256": "aa"},
       {"seed": 2, "outcome": "collision", "sim_time_s": 4.0, "steps": 40, "command_sha256": "bb"}]


def test_equal_records_and_digests():
    other = [{k: v for k, v in r.items() if k != "command_sha256"} for r in reversed(REF)]
    res = compare(REF, other, {"1": "aa", "2": "bb"})
    assert res["equal"] == 2 and res["differ"] == [] and res["missing"] == [] and res["digests_compared"]


def test_a_different_field_a_different_digest_and_a_missing_seed_are_named():
    other = [dict(REF[0], steps=124)]
    res = compare(REF, other)
    assert res["equal"] == 0 and res["differ"][0]["seed"] == 1 and res["differ"][0]["fields"] == ["steps"]
    assert res["missing"] == [2]
    res = compare(REF, [dict(r) for r in REF], {"1": "aa", "2": "cc"})
    assert res["equal"] == 1 and res["differ"][0] == {
        "seed": 2, "fields": ["command_sha256"], "reference": {"outcome": "collision", "sim_time_s": 4.0, "steps": 40},
        "other": {"outcome": "collision", "sim_time_s": 4.0, "steps": 40}}


def test_the_in_process_reference_repeats_bit_for_bit():
    a = in_process("fiveway", "classical", [100000, 100001], time_limit_s=10.0)
    b = in_process("fiveway", "classical", [100001], time_limit_s=10.0)
    assert [d["seed"] for d in a] == [100000, 100001] and len(a[0]["command_sha256"]) == 64
    assert a[1] == b[0] and a[0]["command_sha256"] != a[1]["command_sha256"]
