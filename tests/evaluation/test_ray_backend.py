"""`evaluate --backend ray`: the same record as the local backend, episode for episode, and no
packet leaves the machine (scaleout.init_ray's local settings)."""
import pytest

from stgat_hrl_ros.evaluation.runner import evaluate
from stgat_hrl_ros.scaleout import chunks

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ray_cluster(tx_packets):
    ray = pytest.importorskip("ray")
    before = tx_packets()
    from stgat_hrl_ros.scaleout import init_ray

    init_ray(num_cpus=2)
    yield before
    ray.shutdown()


@pytest.mark.parametrize("scenario,policy", [("roundabout", "classical"), ("fiveway", "gat-hrl")])
def test_ray_backend_equals_local(ray_cluster, scenario, policy):
    kw = dict(episodes=5, seed_start=100000, progress=False)
    local = evaluate(scenario, policy, **kw)
    remote = evaluate(scenario, policy, backend="ray", workers=2, **kw)
    assert remote == local                           # rates, options and every episode's detail


def test_no_packet_left_the_machine(ray_cluster, tx_packets):
    after = tx_packets()
    assert {k: after.get(k, 0) - v for k, v in ray_cluster.items()} == {k: 0 for k in ray_cluster}


def test_chunks_cover_in_order():
    assert chunks(list(range(7)), 3) == [[0, 1, 2], [3, 4], [5, 6]]
    assert chunks([1], 4) == [[1]]


def test_unknown_backend_is_refused():
    with pytest.raises(ValueError, match="backend"):
        evaluate("roundabout", "idm", episodes=1, seed_start=100000, progress=False, backend="spark")
