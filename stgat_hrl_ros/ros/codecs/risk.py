"""/risk/assessment: one RiskAssessment record per frame."""
from __future__ import annotations

import numpy as np

from .records import decode_records, encode_records
from .schema import schema

_RISK = "/risk/assessment"


def encode_risk(stamp_ns: int, risk, cdr: bool = False):
    sch = schema(_RISK)
    row = np.array([[getattr(risk, n) for n in sch.names]], dtype=np.float64)
    return encode_records(sch, stamp_ns, row, cdr=cdr)


def decode_risk(msg, t: float):
    """-> core.risk.RiskAssessment (per_step_cost / agent_risk empty). t: the frame's exact time."""
    from ...core.risk import RiskAssessment

    sch = schema(_RISK)
    a = decode_records(sch, msg, height=1, width=1)[0]
    kw = {}
    for n, v in zip(sch.names, a.tolist()):
        kw[n] = int(v) if sch.fields[sch.col[n]].integer else float(v)
    for flag in ("motion_conflict_queued", "crossing_conflict_standing"):
        kw[flag] = bool(kw.get(flag, 0))
    return RiskAssessment(t=float(t), **kw)
