"""/perception/graph: the eq. 1 graph (T_h history slots x nodes, ego first) as an organised
PointCloud2 records table."""
from __future__ import annotations

from typing import Optional

import numpy as np

from .records import decode_records, encode_records
from .schema import CodecError, schema

_GRAPH = "/perception/graph"


def encode_graph(stamp_ns: int, graph, cdr: bool = False) -> "object":
    sch = schema(_GRAPH)
    feats = np.asarray(graph.feats, dtype=np.float64)
    T_h, N, F = feats.shape
    if F != 10:
        raise ValueError(f"graph feats must be (T_h, N, 10), got {feats.shape}")
    tab = np.empty((T_h, N, len(sch.names)))
    tab[..., 0] = graph.t
    tab[..., 1] = np.arange(T_h)[:, None]
    tab[..., 2] = np.asarray(graph.ids, dtype=np.float64)[None, :]
    tab[..., 3] = graph.mask
    tab[..., 4:14] = feats
    tab[..., 14:16] = np.asarray(graph.sizes, dtype=np.float64)[None, :, :]
    return encode_records(sch, stamp_ns, tab.reshape(T_h * N, len(sch.names)), height=T_h, width=N, cdr=cdr)


def decode_graph(msg, T_h: Optional[int] = None):
    """-> core.perception.features.Graph (feats float64, mask bool, ids int64, sizes float64)."""
    from ...core.perception.features import Graph

    sch = schema(_GRAPH)
    a = decode_records(sch, msg, height=T_h)
    h, w = int(msg.height), int(msg.width)
    if h < 1 or w < 1:
        raise CodecError(sch.topic, "layout", f"graph is {h} x {w}; needs >= 1 history slot and the ego node")
    a = a.reshape(h, w, len(sch.names))
    if np.any(a[..., 0] != a[0, 0, 0]):
        raise CodecError(sch.topic, "value", "field 't' differs between points")
    if np.any(a[:, :, 1] != np.arange(h)[:, None]):
        raise CodecError(sch.topic, "value", "field 't_index' is not the row index")
    ids = a[0, :, 2]
    if np.any(a[:, :, 2] != ids[None, :]) or ids[0] != -1:
        raise CodecError(sch.topic, "value", "field 'node_id' must be constant per column with column 0 = ego (-1)")
    sizes = a[0, :, 14:16]
    if np.any(a[:, :, 14:16] != sizes[None]):
        raise CodecError(sch.topic, "value", "fields 'length'/'width' must be constant per column")
    return Graph(t=float(a[0, 0, 0]), ids=ids.astype(np.int64), feats=np.ascontiguousarray(a[..., 4:14]),
                 mask=a[..., 3].astype(bool), sizes=np.ascontiguousarray(sizes))
