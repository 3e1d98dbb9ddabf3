"""ros/fuzz.py's malformed messages: every kind that breaks the payload is refused by the topic's
codec with a CodecError, the stamp kinds move only the stamp; and the RouteBook keeps the current
episode's route whatever stray halves arrive (the stall the route fuzz found)."""
import numpy as np
import pytest

from stgat_hrl_ros.core.types import CMD_FIELDS, EGO_FIELDS, OBJ_FIELDS
from stgat_hrl_ros.ros import codecs as codec
from stgat_hrl_ros.ros.codecs.primitives import NS_PER_S, header_ns
from stgat_hrl_ros.ros.codecs.schema import CodecError
from stgat_hrl_ros.ros.framesync import RouteBook
from stgat_hrl_ros.ros.fuzz import KINDS, malformed
from stgat_hrl_ros.core.types import ConflictZone, Route

STAMP = 42 * NS_PER_S
RNG = np.random.default_rng(3)


def _route(route_id=3):
    xy = np.cumsum(RNG.random((50, 2)) + 0.1, axis=0)
    return Route(centerline=xy, lane_width=4.0, speed_limit=8.0, route_id=route_id, turn=-1, entry="n", exit="e",
                 conflict_zones=[ConflictZone(10.1, 20.2, False, "merge")])


def _bases():
    ego = np.zeros(len(EGO_FIELDS))
    ego[EGO_FIELDS.index("length")], ego[EGO_FIELDS.index("width")] = 5.0, 2.0
    obj = np.zeros((2, len(OBJ_FIELDS)))
    obj[:, 0] = [3, 8]
    obj[:, OBJ_FIELDS.index("length")], obj[:, OBJ_FIELDS.index("width")] = 4.5, 1.8
    path, info = codec.encode_route(STAMP, _route(), episode=2, seed=7)
    return {
        "objects": (codec.encode_objects(STAMP, obj), codec.decode_objects),
        "ego": (codec.encode_ego_state(STAMP, 0.1, 1, 0, ego), codec.decode_ego_state),
        "command": (codec.encode_command(STAMP, np.zeros(len(CMD_FIELDS))), codec.decode_command),
        "route_info": (info, codec.decode_route_info),
        "route": (path, codec.decode_route_path),
    }


@pytest.mark.parametrize("name", ["objects", "ego", "command", "route_info", "route"])
def test_payload_kinds_are_refused_by_the_codec(name):
    base, decode = _bases()[name]
    decode(base)                                            # the base itself is valid
    for kind in ("nan", "size", "empty", "frame", "layout"):
        m = malformed(base, kind, RNG, newest_ns=STAMP)
        with pytest.raises(CodecError):
            decode(m)
    assert header_ns(base) == STAMP                         # the base is not changed


def test_stamp_kinds_move_only_the_stamp():
    base, decode = _bases()["ego"]
    fut, past = (malformed(base, k, RNG, newest_ns=STAMP) for k in ("future", "past"))
    assert header_ns(fut) == STAMP + 1000 * NS_PER_S and header_ns(past) == 1
    assert decode(fut).ego.tobytes() == decode(base).ego.tobytes()
    assert set(KINDS) == {"nan", "size", "empty", "frame", "layout", "future", "past"}


def test_route_book_keeps_the_current_route_against_stray_halves():
    clock = {"ns": 100 * NS_PER_S}
    book = RouteBook(clock_ns=lambda: clock["ns"])
    p0, i0 = codec.encode_route(1 * NS_PER_S, _route(1), episode=0, seed=7)
    p4, i4 = codec.encode_route(99 * NS_PER_S, _route(4), episode=4, seed=11)
    assert book.put_path(p4) is None and book.put_info(i4).episode == 4
    # an old episode's route replayed, and a half alone with another stamp, after it
    book.put_path(p0)
    book.put_info(i0)
    stray = malformed(p4, "past", RNG, newest_ns=STAMP)
    book.put_path(stray)
    rm = book.for_episode(4, 100 * NS_PER_S)
    assert rm is not None and rm.route.route_id == 4 and rm.stamp_ns == 99 * NS_PER_S
    assert book.for_episode(4, 98 * NS_PER_S) is None       # not before it was published
    with pytest.raises(CodecError, match="future"):
        book.put_info(malformed(i4, "future", RNG, newest_ns=100 * NS_PER_S))
    for k in range(20):                                     # many stray halves: bounded
        book.put_path(codec.encode_route((2 + k) * NS_PER_S, _route(9), episode=9, seed=1)[0])
    assert len(book.paths) <= book.keep and len(book.routes) <= book.keep
    assert book.for_episode(4, 100 * NS_PER_S).route.route_id == 4
    # a restarted bridge: stamps from 1 s again, episode 0
    clock["ns"] = 1 * NS_PER_S
    pn, inn = codec.encode_route(1 * NS_PER_S + 1, _route(6), episode=0, seed=5)
    book.put_path(pn)
    book.put_info(inn)
    assert book.for_episode(0, 2 * NS_PER_S).route.route_id == 6


@pytest.mark.slow
def test_fuzzing_a_running_graph_leaves_nothing_behind():
    """A short bench fuzz: every fuzzed topic's subscribers count rejections, no node restarts, the
    episodes that start after the fuzz are the in-process ones bit for bit."""
    from stgat_hrl_ros.ros.fuzz import FUZZ_TOPICS, bench_fuzz

    rec = bench_fuzz("roundabout", "classical", per_topic=14, episodes=14, rate_hz=100.0, window_s=1.0,
                     recover_s=1.0, log=lambda *_: None)
    assert rec["launcher_rc"] == 0 and not any(rec["restarts"].values()), rec["restarts"]
    counted = {t for per in rec["rejected"].values() for t in per}
    assert counted == set(FUZZ_TOPICS), set(FUZZ_TOPICS) - counted
    after = rec["by_phase"].get("after")
    assert after and after["episodes"] >= 1 and after["equal"] == after["episodes"], rec["by_phase"]
