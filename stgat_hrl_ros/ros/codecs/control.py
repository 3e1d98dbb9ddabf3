"""/control/command: steer, throttle, brake, turn_signal (core.types.CMD_FIELDS), ranges checked."""
from __future__ import annotations

import numpy as np

from ...core.types import CMD_FIELDS
from .records import decode_records, encode_records
from .schema import schema

_CMD = "/control/command"


def encode_command(stamp_ns: int, cmd: np.ndarray, cdr: bool = False):
    c = np.asarray(cmd, dtype=np.float64).reshape(1, len(CMD_FIELDS))
    return encode_records(schema(_CMD), stamp_ns, c, cdr=cdr)


def decode_command(msg) -> np.ndarray:
    """(4,) float64 CMD_FIELDS, ranges checked (rejected, not clipped)."""
    return decode_records(schema(_CMD), msg, height=1, width=1)[0].copy()
