"""localbus.LocalBus (the container's in-process delivery): a stage's value reaches the local
subscribers as the same object, its DDS message is encoded only when it goes to DDS, and a
bridge message fanned out to several nodes is decoded once per decoder."""
from types import SimpleNamespace

from rclpy.qos import DurabilityPolicy

from stgat_hrl_ros.ros.localbus import LocalBus


class _Pub:
    def __init__(self, readers=0, durability=DurabilityPolicy.VOLATILE):
        self.readers, self.sent = readers, []
        self.qos_profile = SimpleNamespace(durability=durability)

    def get_subscription_count(self):
        return self.readers

    def publish(self, msg):
        self.sent.append(msg)


def _encoder(log):
    def enc(stamp, value):
        log.append((stamp, value))
        return ("msg", stamp)
    return enc


def test_value_goes_to_local_subscribers_without_encoding_when_nobody_outside_listens():
    bus, got, enc_log = LocalBus(), [], []
    bus.vsubs["/t"] = [lambda s, v: got.append((s, v))]
    value = object()
    pub = _Pub(readers=0)
    bus.publish_value("/t", pub, 7, value, _encoder(enc_log), data=True)
    assert got == [(7, value)] and got[0][1] is value      # the object itself, not a copy
    assert enc_log == [] and pub.sent == []                 # no DDS reader: never encoded


def test_message_is_encoded_for_an_outside_reader_and_published_after_the_cascade():
    bus, order, enc_log = LocalBus(), [], []
    pub = _Pub(readers=1)
    bus.vsubs["/t"] = [lambda s, v: order.append(("local", len(pub.sent)))]
    bus.publish_value("/t", pub, 3, "v", _encoder(enc_log), data=True)
    assert enc_log == [(3, "v")] and pub.sent == [("msg", 3)]
    assert order == [("local", 0)]                          # local delivery before the DDS copy


def test_container_output_always_reaches_dds_and_latched_topics_too():
    bus, enc_log = LocalBus(), []
    out = _Pub(readers=0)                                   # /control/command: no local subscriber
    bus.publish_value("/cmd", out, 1, "c", _encoder(enc_log), data=True)
    assert out.sent == [("msg", 1)]
    latched = _Pub(readers=0, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    bus.vsubs["/l"] = [lambda s, v: None]
    bus.publish_value("/l", latched, 2, "x", _encoder(enc_log), data=True)
    assert latched.sent == [("msg", 2)]


def test_fanned_out_bridge_message_is_decoded_once_per_decoder_and_per_cascade():
    bus, calls = LocalBus(), []

    def decode(m):
        calls.append(m)
        return {"decoded": m}

    other = lambda m: ("other", m)  # noqa: E731
    seen = []
    bus.subs["/sim/ego/state"] = [lambda m: seen.append(bus.decode_once(m, decode)) for _ in range(4)] + \
                                 [lambda m: seen.append(bus.decode_once(m, other))]
    msg = SimpleNamespace()
    bus.deliver("/sim/ego/state", msg)
    assert len(calls) == 1 and all(v is seen[0] for v in seen[:4]) and seen[4] == ("other", msg)
    bus.deliver("/sim/ego/state", msg)                      # next cascade: decoded afresh
    assert len(calls) == 2 and bus.decoded == {}
