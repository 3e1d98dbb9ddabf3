"""Turn signals of the background traffic: the part of a vehicle's intent a camera can see.

Eq. 1's "driving direction" p of another vehicle is what its indicator shows, not where its
route goes. The model, per traffic vehicle and frame:

- **value**: its route's turn (`RouteSpec.turn`: -1 right, 0 straight, +1 left; the convention of
  EGO_FIELDS / CMD_FIELDS "turn_signal" and `Route.turn`). A straight-through vehicle shows 0.
- **window**: on from `distance_m` of arc length before the end of its entry arm
  (`RouteSpec.junction_s[0]`, the junction entry) and kept on through the junction until it is on
  its exit arm (`junction_s[1]`); off before and after. The junction entry is the last point
  before the junction: it lies before the route's first conflict zone (roundabout 15.5-16.8 m,
  five-way 7-9 m after it) and at or before the point where its path parts from the other
  routes of its entry lane (five-way: exactly there; roundabout: where it leaves the ring lane
  it shares, 30.8 m after it for a right turn, 61.6 m for a left turn), so the signal is on
  before anything depends on it.
- **behaviour class**, one per vehicle for its whole life: a share `never_share` never signals
  (shows 0), a share `wrong_share` shows a wrong direction in its window (a turning vehicle the
  opposite one, a straight-through vehicle left or right with equal odds), the rest signal as
  above. The class is a hash of (episode key, vehicle id): deterministic per episode seed and
  drawn from no random stream the traffic uses, so the traffic drives exactly as without signals.

`ScenarioEnv(intent=...)` picks what the observation's object turn_signal field carries:
"signal" (this model, the default), "oracle" (the route's turn at every frame: what every vehicle
will do, which no sensor sees; the behaviour before signals existed, for comparisons), "none"
(0 for every vehicle: no intent information).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from .network import ScenarioMap

INTENTS = ("signal", "oracle", "none")
DEFAULT_INTENT = "signal"
# [m] arc length before the junction entry where the indicator goes on: 30 m is the distance
# traffic codes ask for before a turn (e.g. California Vehicle Code 22108: "not less than the
# last 100 feet"), 3 s at the 10 m/s speed limit
SIGNAL_DISTANCE_M = 30.0
# share of vehicles that never signal. 0.0 by default: a benchmark default that leaves the
# indicator reliable where it is on, so the effect of observable intent (timing: nothing before
# the window) is measured alone; field counts of real traffic are far worse (~25 % of turns
# unsignalled, Ponziani 2012, SAE 2012-01-0261) and are a robustness setting, not the default
NEVER_SIGNAL_SHARE = 0.0
WRONG_SIGNAL_SHARE = 0.0    # share of vehicles that signal the wrong way (0.0: see above)

HONEST, NEVER, WRONG = 0, 1, 2

_M64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser on uint64 arrays (wrapping arithmetic)."""
    with np.errstate(over="ignore"):
        z = (x + np.uint64(0x9E3779B97F4A7C15)) & _M64
        z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & _M64
        z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & _M64
        return z ^ (z >> np.uint64(31))


def unit_hash(key: int, ids: np.ndarray, stream: int) -> np.ndarray:
    """Uniform [0, 1) per id: a hash of (key, id, stream); no random generator involved."""
    ids = np.asarray(ids, dtype=np.int64).astype(np.uint64)
    with np.errstate(over="ignore"):
        k = _splitmix64(np.array([int(key) & 0xFFFFFFFFFFFFFFFF], dtype=np.uint64)
                        ^ np.uint64(stream * 0x2545F4914F6CDD1D & 0xFFFFFFFFFFFFFFFF))
        h = _splitmix64(ids ^ k)
    return (h >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def episode_key(np_random: np.random.Generator) -> int:
    """A 64-bit key from a generator's current state, without drawing from it (the traffic's
    random stream stays untouched): the same seed gives the same key."""
    state = repr(sorted(np_random.bit_generator.state.items())).encode()
    return int.from_bytes(hashlib.blake2b(state, digest_size=8).digest(), "little")


@dataclass(frozen=True)
class SignalParams:
    """distance_m [m] >= 0; never_share, wrong_share: shares of vehicles in [0, 1], sum <= 1."""

    distance_m: float = SIGNAL_DISTANCE_M
    never_share: float = NEVER_SIGNAL_SHARE
    wrong_share: float = WRONG_SIGNAL_SHARE

    def __post_init__(self) -> None:
        if not np.isfinite(self.distance_m) or self.distance_m < 0:
            raise ValueError(f"signal_distance_m must be a finite distance >= 0 [m], got {self.distance_m}")
        for name in ("never_share", "wrong_share"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name.replace('_share', '_signal_share')} must be in [0, 1], got {v}")
        if self.never_share + self.wrong_share > 1.0 + 1e-12:
            raise ValueError("never_signal_share + wrong_signal_share must be <= 1")

    @classmethod
    def from_kwargs(cls, signal_distance_m: float = SIGNAL_DISTANCE_M, never_signal_share: float = NEVER_SIGNAL_SHARE,
                    wrong_signal_share: float = WRONG_SIGNAL_SHARE) -> SignalParams:
        """From make_env's keyword names (signal_distance_m, never_signal_share, wrong_signal_share)."""
        return cls(float(signal_distance_m), float(never_signal_share), float(wrong_signal_share))


class TurnSignals:
    """The signal model of one scenario map (see the module doc); stateless per frame."""

    def __init__(self, smap: ScenarioMap, params: SignalParams = SignalParams()) -> None:
        self.params = params
        self.turn = np.array([r.turn for r in smap.routes], dtype=np.float64)
        self.s_on = np.array([r.junction_s[0] for r in smap.routes]) - params.distance_m
        self.s_off = np.array([r.junction_s[1] for r in smap.routes], dtype=np.float64)
        self.key = 0

    def reset(self, key: int) -> None:
        """A new episode: `key` (episode_key) decides every vehicle's behaviour class."""
        self.key = int(key)

    def behaviour(self, ids: np.ndarray) -> np.ndarray:
        """(N,) int: HONEST / NEVER / WRONG per vehicle id (fixed for the episode)."""
        u = unit_hash(self.key, ids, 1)
        p = self.params
        return np.where(u < p.never_share, NEVER, np.where(u < p.never_share + p.wrong_share, WRONG, HONEST))

    def window(self, routes: np.ndarray, s: np.ndarray) -> np.ndarray:
        """(N,) bool: the indicator is on (for an honest vehicle) at arc length s of its route."""
        r = np.asarray(routes, dtype=np.int64)
        s = np.asarray(s, dtype=np.float64)
        return (s >= self.s_on[r]) & (s < self.s_off[r])

    def observe(self, routes: np.ndarray, s: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """(N,) float64 in {-1, 0, 1}: what each vehicle's indicator shows now."""
        r = np.asarray(routes, dtype=np.int64)
        turn = self.turn[r]
        beh = self.behaviour(ids)
        # the wrong direction: a turning vehicle the opposite one, a straight one left or right
        coin = np.where(unit_hash(self.key, ids, 2) < 0.5, -1.0, 1.0)
        wrong = np.where(turn != 0, -turn, coin)
        shown = np.where(beh == WRONG, wrong, np.where(beh == NEVER, 0.0, turn))
        return np.where(self.window(r, s), shown, 0.0)
