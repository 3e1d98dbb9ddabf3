"""Are two ways of running the same episodes the same? (`stgat-hrl bench parity`)

The reference is the in-process run on this machine, in this process, now: every episode's
outcome, sim time, step count and the sha256 of the float64 commands it applied (equal digests =
bit-identical episodes). The other side is the node graph in synchronous mode (the bridge's record
carries the same digests) or the Ray backend of `evaluate` (outcome, sim time, steps: its
records are compared field for field). Never a record from another machine: torch's floats
differ between CPUs, so a learned episode is only comparable with one driven on the same CPU.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence

FIELDS = ("outcome", "sim_time_s", "steps")


def in_process(scenario: str, policy: str, seeds: Sequence[int], time_limit_s: Optional[float] = None,
               sensor: str = "front") -> List[Dict]:
    """The reference: each seed driven in-process, with its command digest."""
    from ..drivers.registry import make_driver
    from ..scaleout import one_thread
    from ..sim import make_env
    from .runner import drive_episode

    one_thread()             # as the graph's nodes and every evaluation worker compute
    env = make_env(scenario, time_limit_s=time_limit_s)
    driver = make_driver(policy, scenario=scenario, sensor=sensor)
    return [drive_episode(env, driver, s, command_sha256=True) for s in seeds]


def compare(reference: List[Dict], other: List[Dict], digests: Optional[Dict[str, str]] = None) -> Dict:
    """Episode for episode by seed: FIELDS equal, and the command digests where `digests` (the
    other side's {seed: sha256}) is given. Returns counts and the differing seeds."""
    by_seed = {int(d["seed"]): d for d in other}
    differ, missing = [], []
    for r in reference:
        o = by_seed.get(int(r["seed"]))
        if o is None:
            missing.append(int(r["seed"]))
            continue
        bad = [f for f in FIELDS if o.get(f) != r.get(f)]
        if digests is not None and digests.get(str(r["seed"])) != r.get("command_sha256"):
            bad.append("command_sha256")
        if bad:
            differ.append({"seed": int(r["seed"]), "fields": bad, "reference": {f: r.get(f) for f in FIELDS},
                           "other": {f: o.get(f) for f in FIELDS}})
    n = len(reference)
    return {"episodes": n, "equal": n - len(differ) - len(missing), "differ": differ, "missing": missing,
            "digests_compared": digests is not None}
