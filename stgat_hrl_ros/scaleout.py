"""Ray for scale-out: the one place a Ray cluster is joined or started.

Local by default (a cluster of this machine's cores), or an existing cluster by address. A local
start keeps every packet on the machine: Ray's usage-stats probe of the cloud metadata address
runs even with reporting off, so the local start disables reporting, points the Ray processes'
HTTP proxy at a closed local port, binds to 127.0.0.1 and starts no dashboard. None of this is
forced on a cluster given by address.
"""
from __future__ import annotations

import os
from typing import Callable, Iterable, List, Optional, Sequence, TypeVar

T = TypeVar("T")
R = TypeVar("R")

LOCAL_ENV = {"RAY_USAGE_STATS_ENABLED": "0", "HTTP_PROXY": "http://127.0.0.1:9", "http_proxy": "http://127.0.0.1:9",
             "OMP_NUM_THREADS": "1"}


def init_ray(address: Optional[str] = None, num_cpus: Optional[int] = None, object_store_mb: int = 200):
    """Join the cluster at `address`, or start a local one with `num_cpus` workers (default: all
    cores). Returns the ray module. Idempotent: an already initialised Ray is reused."""
    import ray

    if ray.is_initialized():
        return ray
    if address:
        ray.init(address=address, runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}})
        return ray
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"       # read by this process's ray.init itself
    saved = {k: os.environ.get(k) for k in LOCAL_ENV}
    os.environ.update(LOCAL_ENV)                      # inherited by the processes ray.init starts
    try:
        ray.init(num_cpus=num_cpus or os.cpu_count() or 1, include_dashboard=False, _node_ip_address="127.0.0.1",
                 object_store_memory=object_store_mb * 1024 * 1024, log_to_driver=False,
                 runtime_env={"env_vars": dict(LOCAL_ENV)})
    finally:
        for k, v in saved.items():                    # the user's shell environment stays as it was
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return ray


def one_thread() -> None:
    """Compute on one thread, as every worker does (OMP_NUM_THREADS=1): torch's kernels round
    differently with another thread count (an in-process gat-hrl episode on two threads ended 0.2 s
    later than on one), so episodes run in this process, in local workers and on Ray agree only
    when each runs single-threaded."""
    import sys

    os.environ["OMP_NUM_THREADS"] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def local_pool(workers: int):
    """A pool of `workers` local processes that start fresh (spawn, not fork): a child forked from
    a process that has already run torch can find its OpenMP thread pool locked and hang at its
    first tensor operation (an evaluation of gat-hrl with --workers 2 did, at the first ST-GAT)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


def chunks(items: Sequence[T], n: int) -> List[List[T]]:
    """`items` in n contiguous, near-equal chunks (fewer when there are fewer items)."""
    n = max(1, min(n, len(items)))
    k, r = divmod(len(items), n)
    out, i = [], 0
    for j in range(n):
        m = k + (1 if j < r else 0)
        out.append(list(items[i:i + m]))
        i += m
    return [c for c in out if c]


def _run_chunk(fn, chunk):
    return [fn(x) for x in chunk]


def ray_map(fn: Callable[[T], R], items: Sequence[T], workers: int, address: Optional[str] = None,
            chunk_size: int = 4) -> Iterable[R]:
    """fn over items on Ray tasks, `chunk_size` items a task (a task round trip costs
    milliseconds: ship whole episodes), results yielded in the order of `items`."""
    ray = init_ray(address, num_cpus=None if address else workers)
    task = ray.remote(num_cpus=1)(_run_chunk)
    parts = [list(items[i:i + chunk_size]) for i in range(0, len(items), chunk_size)]
    refs = [task.remote(fn, c) for c in parts]
    for ref in refs:
        yield from ray.get(ref)
