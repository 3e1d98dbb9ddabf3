"""ST-GAT trajectory predictor (paper section III-A, eqs. 1-4), plain torch.

Input   G_{t-T_h:t}: feats (B, T_h, N, 10) eq. 1 features in the map frame, order
        [x, y, yaw, vx, vy, ax, ay, wx, wy, p], plus mask (B, T_h, N) bool (node observed at that
        frame). Node 0 is the ego. Padding nodes are all-False columns. Values at masked entries are
        never read (they may be NaN).
Output  traj (B, N, T_f, 3) [x, y, yaw] map frame at t+dt .. t+T_f dt, and the latent
        c_t (B, N, D) per node (eq. 3); c_t[:, 0] is the ego's scene latent that the planner and
        controller concatenate (eq. 7). D = `STGATConfig.latent_dim` = 32 for the default weights
        (weights/stgat_default.json records it).

Pipeline (one forward pass for every node of every frame in the batch, no Python loop over agents):
  1. `prepare` (numpy, float64; mapless, translation/rotation invariant): every feature is moved
     into the ego frame at t (origin = ego position at t, x axis = ego heading at t; same math as
     core.perception.features.to_ego_frame, tested); in addition each node's own history is expressed in its
     own reference frame (its latest observed pose), which is where the decoder predicts.
  2. f_gat (eq. 2): per history frame a multi-head masked graph-attention layer over the nodes
     present at that frame (observed nodes attend to observed nodes, an unobserved node only to
     itself), with a learned per-head distance bias. An unobserved node is never a key and its
     inputs are zeroed before anything else, so it has no influence on any other node
     (tests/core/prediction/test_stgat.py).
  3. f_enc (eq. 3): GRU over the T_h frames per node -> c_t.
  4. f_dec (eq. 4): GRU decoder run from h0 = c_t over T_f / dec_chunk steps, each step emitting
     `dec_chunk` (dx, dy, dyaw) increments in the node's reference frame; the cumulative sum is a
     residual on top of the constant-velocity extrapolation (so an untrained net is CV).
     dec_chunk = 1 is the classic 30-step GRU decoder; the default 10 (3 GRU steps of 1 s, each
     emitting 10 steps through the linear head) keeps the decoder recurrent but is 10x fewer
     sequential steps: on one CPU thread every aten op costs microseconds, so latency is set by
     the number of sequential ops, not by FLOPs.
  5. inference runs `FastSTGAT`: the same parameters and math with fused/precomputed ops
     (identical outputs to float rounding, tested), ~0.5-1 ms/frame for 32 agents.

Why plain torch and not PyG: the graphs are tiny (<= 64 nodes) and dense (every vehicle may
interact with every other), so a dense (N x N) masked attention is a couple of batched matmuls;
PyG's sparse scatter kernels only pay off on large sparse graphs, add a heavy dependency and
per-call overhead that would by itself exceed the 1 ms/frame budget.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Dict, Optional, Tuple

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from ...config import WEIGHTS_DIR
from ..geometry import wrap_angle
from ..weights import WeightsError, read_weights, write_weights

DEFAULT_WEIGHTS = WEIGHTS_DIR / "stgat_default.pt"


DEFAULT_MANIFEST = WEIGHTS_DIR / "stgat_default.json"


N_FEATS = 10


# fixed input scales (metres, m/s, m/s^2, rad/s): keeps inputs O(1) without data-dependent stats
POS_SCALE = 20.0


LOCAL_POS_SCALE = 10.0


VEL_SCALE = 10.0


ACC_SCALE = 3.0


IN_DIM = 11 + 6 + 1  # ego-frame feats (yaw as cos/sin) + own-frame history + mask flag


@dataclass
class STGATConfig:
    T_h: int = 10
    T_f: int = 30
    dt: float = 0.1
    d_model: int = 32
    heads: int = 2
    latent_dim: int = 32     # D: size of c_t (the ego's c_t is what eq. 7 concatenates)
    dec_chunk: int = 10      # decoder GRU steps = T_f / dec_chunk
    dist_scale: float = 20.0

    def __post_init__(self):
        if self.T_f % self.dec_chunk:
            raise ValueError(f"T_f={self.T_f} must be a multiple of dec_chunk={self.dec_chunk}")
        if self.d_model % self.heads:
            raise ValueError(f"d_model={self.d_model} must be a multiple of heads={self.heads}")

    @classmethod
    def from_dict(cls, d: Dict) -> "STGATConfig":
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise WeightsError(f"unknown STGAT config keys {sorted(unknown)}")
        return cls(**d)


def to_frame(feats: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Eq. 1 features (..., 10) into the frame with origin `pose` (..., 3) = (x0, y0, psi), pose
    broadcasting against feats[..., 0]: positions translated and rotated by -psi, the vectors
    (v, a, w) rotated by -psi, yaw - psi (wrapped), p unchanged. With a single pose this is exactly
    core.perception.features.to_ego_frame (tested against it); this version broadcasts over many poses."""
    f = np.asarray(feats, dtype=np.float64)
    pose = np.asarray(pose, dtype=np.float64)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    out = np.empty(np.broadcast_shapes(f.shape, pose.shape[:-1] + (f.shape[-1],)))
    for i, j, ox, oy in ((0, 1, pose[..., 0], pose[..., 1]), (3, 4, 0.0, 0.0), (5, 6, 0.0, 0.0),
                         (7, 8, 0.0, 0.0)):
        u, v = f[..., i] - ox, f[..., j] - oy
        out[..., i] = c * u + s * v
        out[..., j] = -s * u + c * v
    out[..., 2] = wrap_angle(f[..., 2] - pose[..., 2])
    out[..., 9] = f[..., 9]
    return out


def latest_valid(mask: np.ndarray):
    """mask (B, T, N) -> index (B, N) of each node's latest observed frame (0 if never), age [frames]."""
    T = mask.shape[1]
    idx = np.where(mask, np.arange(T)[None, :, None], 0).max(axis=1)
    return idx, (T - 1) - idx


@dataclass
class Prepared:
    """Model inputs for a batch of graphs. x (B, T, N, IN_DIM) float32, zero where unobserved,
    unscaled (the net applies INPUT_SCALE); pos (B, T, N, 2) float32 ego-frame positions [m];
    mask (B, T, N) bool; ref (B, N, 3) float64 each node's reference pose (latest observed, map
    frame); cv (B, N, T_f, 2) float32 the constant-velocity displacement in the reference frame
    (the prior the net corrects)."""
    x: np.ndarray
    pos: np.ndarray
    mask: np.ndarray
    ref: np.ndarray
    cv: np.ndarray


# x layout: ego frame [x, y, vx, vy, ax, ay, wx, wy, cos yaw, sin yaw, p],
#           own (reference) frame [x, y, vx, vy, cos dyaw, sin dyaw], mask flag
INPUT_SCALE = np.array([1 / POS_SCALE] * 2 + [1 / VEL_SCALE] * 2 + [1 / ACC_SCALE] * 2 + [1.0] * 5
                       + [1 / LOCAL_POS_SCALE] * 2 + [1 / VEL_SCALE] * 2 + [1.0] * 3, dtype=np.float32)


_VEC = np.array([0, 1, 3, 4, 5, 6, 7, 8])


def prepare(feats: np.ndarray, mask: np.ndarray, T_f: int = 30, dt: float = 0.1) -> Prepared:
    """Map-frame graphs feats (B, T_h, N, 10) + mask (B, T_h, N) -> model inputs (see Prepared).
    Values at masked entries are never read (may be NaN). Node 0 is the ego; its pose at t is the
    origin of the ego frame (same transform as core.perception.features.to_ego_frame / `to_frame`), so the
    inputs are invariant to a rotation/translation of the whole scene. Written as a few whole-array
    numpy ops (this runs once per frame in the prediction stage)."""
    mask = np.asarray(mask, dtype=bool)
    f = np.where(mask[..., None], np.asarray(feats, dtype=np.float64), 0.0)
    B, T, N, _ = f.shape
    ego = f[:, -1, 0, :3]                                       # (B, 3)
    c = np.cos(ego[:, 2]).reshape(B, 1, 1, 1)
    s = np.sin(ego[:, 2]).reshape(B, 1, 1, 1)
    ux = f[..., _VEC[0::2]]                                     # x parts of pos, vel, acc, w
    uy = f[..., _VEC[1::2]]
    ux[..., 0] -= ego[:, 0, None, None]
    uy[..., 0] -= ego[:, 1, None, None]
    x = np.empty((B, T, N, IN_DIM), dtype=np.float32)
    x[..., 0:8:2] = c * ux + s * uy                             # R(-psi) u, ego frame
    x[..., 1:8:2] = c * uy - s * ux
    yaw_e = f[..., 2] - ego[:, 2, None, None]
    x[..., 8] = np.cos(yaw_e)
    x[..., 9] = np.sin(yaw_e)
    x[..., 10] = f[..., 9]
    idx, age = latest_valid(mask)
    bi = np.arange(B)[:, None]
    ni = np.arange(N)[None, :]
    ref = f[bi, idx, ni, :3]                                    # (B, N, 3) latest observed pose
    co = np.cos(ref[..., 2])[:, None]                           # (B, 1, N)
    so = np.sin(ref[..., 2])[:, None]
    dx = f[..., 0] - ref[:, None, :, 0]
    dy = f[..., 1] - ref[:, None, :, 1]
    vx, vy = f[..., 3], f[..., 4]
    x[..., 11] = co * dx + so * dy                              # each node in its own frame
    x[..., 12] = co * dy - so * dx
    x[..., 13] = co * vx + so * vy
    x[..., 14] = co * vy - so * vx
    yaw_o = f[..., 2] - ref[:, None, :, 2]
    x[..., 15] = np.cos(yaw_o)
    x[..., 16] = np.sin(yaw_o)
    x[..., 17] = 1.0
    x[~mask] = 0.0
    ref_v = x[bi, idx, ni, 13:15].astype(np.float64)            # (B, N, 2) own-frame velocity
    tau = (np.arange(1, T_f + 1) + age[..., None]) * dt          # (B, N, T_f)
    cv = (ref_v[:, :, None, :] * tau[..., None]).astype(np.float32)
    pos = np.ascontiguousarray(x[..., 0:2])
    return Prepared(x=x, pos=pos, mask=mask, ref=ref, cv=cv)


def local_to_map(local: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """(B, N, T_f, 3) [x, y, dyaw] in the reference frames `ref` (B, N, 3) -> map frame."""
    c, s = np.cos(ref[..., 2])[..., None], np.sin(ref[..., 2])[..., None]
    out = np.empty(local.shape, dtype=np.float64)
    out[..., 0] = ref[..., 0, None] + c * local[..., 0] - s * local[..., 1]
    out[..., 1] = ref[..., 1, None] + s * local[..., 0] + c * local[..., 1]
    out[..., 2] = ref[..., 2, None] + local[..., 2]
    return out


def map_to_local(xy_yaw: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Inverse of local_to_map: (B, N, T_f, 3) map [x, y, yaw] -> reference frame [x, y, dyaw]."""
    c, s = np.cos(ref[..., 2])[..., None], np.sin(ref[..., 2])[..., None]
    dx = xy_yaw[..., 0] - ref[..., 0, None]
    dy = xy_yaw[..., 1] - ref[..., 1, None]
    out = np.empty(xy_yaw.shape, dtype=np.float64)
    out[..., 0] = c * dx + s * dy
    out[..., 1] = -s * dx + c * dy
    out[..., 2] = wrap_angle(xy_yaw[..., 2] - ref[..., 2, None])
    return out


# ------------------------------------------------------------------------------------------------
# model
def _gru_step(gi: torch.Tensor, h: torch.Tensor, w_hh_t: torch.Tensor, b_hh: torch.Tensor) -> torch.Tensor:
    """One GRU step (torch.nn.GRU gate layout r, z, n) with the input projection gi precomputed."""
    H = h.shape[-1]
    gh = torch.addmm(b_hh, h, w_hh_t)
    rz = torch.sigmoid(gi[:, : 2 * H] + gh[:, : 2 * H])
    n = torch.tanh(gi[:, 2 * H:] + rz[:, :H] * gh[:, 2 * H:])
    return n + rz[:, H:] * (h - n)


class DenseGAT(nn.Module):
    """Multi-head graph attention (Velickovic et al. 2018) on a dense, masked graph.

    z (B, T, N, d), pos (B, T, N, 2) [m], mask (B, T, N) -> (B, T, N, d), per frame:
    e_ij = LeakyReLU(a_dst . W z_i + a_src . W z_j) - softplus(beta_h) |p_i - p_j| / dist_scale,
    softmax over j in {observed nodes at that frame} U {i} (only {i} for an unobserved i, so
    nothing depends on the values at masked entries); heads concatenated."""

    def __init__(self, d: int, heads: int, dist_scale: float):
        super().__init__()
        self.h = heads
        self.dh = d // heads
        self.W = nn.Linear(d, d, bias=False)
        self.a = nn.Parameter(torch.randn(d, 2) * 0.1)   # per head: (dh, [a_src, a_dst])
        self.beta = nn.Parameter(torch.zeros(heads))
        self.dist_scale = float(dist_scale)

    def forward(self, z: torch.Tensor, pos: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        B, T, N, d = z.shape
        wh = self.W(z)                                                    # (B, T, N, d)
        # per-head scores: (wh . a) restricted to each head's block of channels
        s = torch.einsum("btnhc,hcs->btnhs", wh.view(B, T, N, self.h, self.dh),
                         self.a.view(self.h, self.dh, 2))
        s = s.permute(0, 1, 3, 2, 4)                                      # (B, T, H, N, 2)
        e = F.leaky_relu(s[..., 1].unsqueeze(-1) + s[..., 0].unsqueeze(-2), 0.2)
        px, py = pos[..., 0], pos[..., 1]
        dx = px.unsqueeze(-1) - px.unsqueeze(-2)
        dy = py.unsqueeze(-1) - py.unsqueeze(-2)
        # sqrt with an epsilon: cdist/hypot have a NaN gradient at zero distance (the diagonal)
        dist = torch.sqrt(dx * dx + dy * dy + 1e-6) / self.dist_scale      # (B, T, N, N)
        eye = torch.eye(N, dtype=torch.bool, device=z.device)
        # an observed node attends to the observed nodes, an unobserved one only to itself
        allowed = (mask.unsqueeze(-1) & mask.unsqueeze(-2)) | eye
        e = e - F.softplus(self.beta).view(1, 1, -1, 1, 1) * dist.unsqueeze(2)
        e = e.masked_fill(~allowed.unsqueeze(2), float("-inf"))
        att = torch.softmax(e, dim=-1)
        out = att @ wh.view(B, T, N, self.h, self.dh).transpose(2, 3)     # (B, T, H, N, dh)
        return out.transpose(2, 3).reshape(B, T, N, d)


class STGAT(nn.Module):
    """The network on prepared inputs: forward(x, pos, mask) -> (res (B, N, T_f, 3), c (B, N, D)).
    res is the residual displacement [x, y, yaw] in each node's reference frame, added to the CV
    prior by the caller (`STGATPredictor`, training loss)."""

    def __init__(self, cfg: Optional[STGATConfig] = None):
        super().__init__()
        self.cfg = cfg = cfg or STGATConfig()
        d, D = cfg.d_model, cfg.latent_dim
        self.T_f = cfg.T_f
        self.chunk = cfg.dec_chunk
        self.embed = nn.Linear(IN_DIM, d)
        self.register_buffer("in_scale", torch.from_numpy(INPUT_SCALE.copy()), persistent=False)
        self.gat = DenseGAT(d, cfg.heads, cfg.dist_scale)
        self.enc = nn.GRU(d, D, batch_first=True)          # parameters only; run by _gru_step
        self.n_dec = cfg.T_f // cfg.dec_chunk
        self.dec_in = nn.Parameter(torch.randn(self.n_dec, d) * 0.1)
        self.dec = nn.GRU(d, D, batch_first=True)
        self.head = nn.Linear(D, cfg.dec_chunk * 3)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)

    def encode(self, x: torch.Tensor, pos: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """f_gat + f_enc (eqs. 2-3) -> c_t (B, N, D)."""
        B, T, N, _ = x.shape
        z = F.relu(self.embed(x * self.in_scale))
        z = z + F.elu(self.gat(z, pos, mask))
        z = z.transpose(1, 2).reshape(B * N, T, -1)
        gi = F.linear(z, self.enc.weight_ih_l0, self.enc.bias_ih_l0)     # all input projections at once
        w_hh_t = self.enc.weight_hh_l0.t()
        h = torch.zeros(B * N, self.cfg.latent_dim, dtype=x.dtype, device=x.device)
        for t in range(T):
            h = _gru_step(gi[:, t], h, w_hh_t, self.enc.bias_hh_l0)
        return h.view(B, N, -1)

    def decode(self, c: torch.Tensor) -> torch.Tensor:
        """f_dec (eq. 4): c (B, N, D) -> residual (B, N, T_f, 3) in the reference frame."""
        B, N, D = c.shape
        h = c.reshape(B * N, D)
        # the decoder inputs are learned constants, so their projections are node-independent
        gi = F.linear(self.dec_in, self.dec.weight_ih_l0, self.dec.bias_ih_l0)   # (n_dec, 3D)
        w_hh_t = self.dec.weight_hh_l0.t()
        outs = []
        for k in range(self.n_dec):
            h = _gru_step(gi[k].expand(B * N, -1), h, w_hh_t, self.dec.bias_hh_l0)
            outs.append(h)
        o = torch.stack(outs, dim=1)                                        # (BN, n_dec, D)
        inc = self.head(o).view(B, N, self.T_f, 3)
        return inc.cumsum(dim=2)

    def forward(self, x: torch.Tensor, pos: torch.Tensor, mask: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        c = self.encode(x, pos, mask)
        return self.decode(c), c


class FastSTGAT:
    """Inference-only evaluation of an STGAT with the same parameters and the same math, arranged
    for a small per-op count on one CPU thread (every aten op costs a few microseconds here, so
    the op count, not the FLOPs, sets the latency):
      * GAT scores folded into the projection: one matmul gives W z and a . W z for all heads;
      * the key mask expressed as geometry (an unobserved node is moved so far away that its
        distance bias underflows its attention weight to exactly 0), then distance bias and scores
        in one addcmul -- no (N x N) boolean ops;
      * contiguous score vectors before the (N x N) broadcast (4x cheaper in ATen);
      * GRU: input projections for all T_h frames in two matmuls (r|z and n gates), the r|z
        hidden bias folded in; each step is addmm, sigmoid, addmm, addcmul, tanh, lerp;
      * decoder inputs are learned constants, so their gate projections are precomputed.
    Agrees with STGAT.forward to float32 rounding (tests/core/prediction/test_stgat.py)."""

    def __init__(self, model: STGAT):
        with torch.no_grad():
            cfg = model.cfg
            d, D, H = cfg.d_model, cfg.latent_dim, cfg.heads
            self.cfg, self.d, self.D, self.H, self.dh = cfg, d, D, H, d // H
            self.We_t = (model.embed.weight * model.in_scale).t().contiguous()   # input scale folded in
            self.be = model.embed.bias.detach().clone()
            g = model.gat
            W_t = g.W.weight.t()                                             # (d, d)
            A = torch.zeros(d, 2 * H)
            a = g.a.view(H, self.dh, 2)
            for h in range(H):                                               # block-diagonal a
                A[h * self.dh:(h + 1) * self.dh, h] = a[h, :, 1]             # dst (query) score
                A[h * self.dh:(h + 1) * self.dh, H + h] = a[h, :, 0]         # src (key) score
            self.Wcat = torch.cat([W_t, W_t @ A], dim=1).contiguous()       # (d, d + 2H)
            self.negbeta = (-F.softplus(g.beta) / g.dist_scale).view(H, 1, 1).clone()
            e = model.enc
            self.e_Wrz = e.weight_ih_l0[: 2 * D].t().contiguous()
            self.e_Wn = e.weight_ih_l0[2 * D:].t().contiguous()
            self.e_brz = (e.bias_ih_l0[: 2 * D] + e.bias_hh_l0[: 2 * D]).clone()
            self.e_bn = e.bias_ih_l0[2 * D:].clone()
            self.e_Hrz = e.weight_hh_l0[: 2 * D].t().contiguous()
            self.e_Hn = e.weight_hh_l0[2 * D:].t().contiguous()
            self.e_bhn = e.bias_hh_l0[2 * D:].clone()
            dm = model.dec
            gi = F.linear(model.dec_in, dm.weight_ih_l0, dm.bias_ih_l0)      # (n_dec, 3D)
            self.d_crz = (gi[:, : 2 * D] + dm.bias_hh_l0[: 2 * D]).unsqueeze(1).clone()   # (n_dec, 1, 2D)
            self.d_gn = gi[:, 2 * D:].unsqueeze(1).clone()
            self.d_Hrz = dm.weight_hh_l0[: 2 * D].t().contiguous()
            self.d_Hn = dm.weight_hh_l0[2 * D:].t().contiguous()
            self.d_bhn = dm.bias_hh_l0[2 * D:].clone()
            self.Wo_t = model.head.weight.t().contiguous()
            self.bo = model.head.bias.detach().clone()
            self.n_dec = model.n_dec
            # distance [m] at which the weakest head's bias reaches -1e4 (see _run); far * 65 stays
            # well inside float32
            self.far = float(min(max(1e6, 1e4 / float(self.negbeta.abs().min())), 1e12))
            self.far_cache: Dict[int, torch.Tensor] = {}

    def __call__(self, x: torch.Tensor, pos: torch.Tensor, mask: torch.Tensor):
        with torch.inference_mode():
            return self._run(x, pos, mask)

    def _run(self, x, pos, mask):
        B, T, N, _ = x.shape
        d, D, H, dh = self.d, self.D, self.H, self.dh
        # time-major node sequences: (T, B, N, .)
        xt = x.transpose(0, 1).reshape(T * B * N, -1)
        z = torch.relu(torch.addmm(self.be, xt, self.We_t))                 # (TBN, d)
        y = z @ self.Wcat                                                     # (TBN, d + 2H)
        y = y.view(T * B, N, d + 2 * H)
        # contiguous first: a broadcast add over a transposed view is ~4x slower in ATen
        s = y[..., d:].transpose(1, 2).contiguous()                           # (TB, 2H, N)
        e = F.leaky_relu(s[:, :H].unsqueeze(-1) + s[:, H:].unsqueeze(-2), 0.2)   # (TB, H, N, N)
        # The key mask as geometry: an unobserved node k is moved to x = far * (k + 1), so its
        # distance to every other node is >= far and its distance bias <= -1e4 (exp underflows to
        # exactly 0): observed nodes never attend to it, it attends only to itself -- the same
        # attention as the explicit mask of DenseGAT, with one `where` on (T, B, N, 2) instead of
        # four ops on (T, B, N, N).
        far = self.far_cache.get(N)
        if far is None:
            far = self.far_cache.setdefault(N, torch.stack(
                [self.far * torch.arange(1, N + 1, dtype=torch.float32), torch.zeros(N)], dim=-1))
        p = torch.where(mask.unsqueeze(-1), pos, far).transpose(0, 1).reshape(T * B, N, 2)
        px, py = p[..., 0].contiguous(), p[..., 1].contiguous()
        # x and y separately: a broadcast over a trailing dim of 2 is ~7x slower in ATen
        dist = torch.hypot(px.unsqueeze(-1) - px.unsqueeze(-2), py.unsqueeze(-1) - py.unsqueeze(-2))
        e = torch.addcmul(e, self.negbeta, dist.unsqueeze(1))
        att = torch.softmax(e, dim=-1)
        wh = y[..., :d].reshape(T * B, N, H, dh).transpose(1, 2)              # (TB, H, N, dh)
        g = (att @ wh).transpose(1, 2).reshape(T * B * N, d)
        z = z + F.elu(g)
        gi_rz = torch.addmm(self.e_brz, z, self.e_Wrz).view(T, B * N, 2 * D).unbind(0)
        gi_n = torch.addmm(self.e_bn, z, self.e_Wn).view(T, B * N, D).unbind(0)
        # step 0 from h = 0: the hidden projections are just the biases
        r, u = torch.sigmoid(gi_rz[0]).chunk(2, dim=1)
        n = torch.tanh(torch.addcmul(gi_n[0], r, self.e_bhn))
        h = n - u * n
        for t in range(1, T):
            r, u = torch.sigmoid(torch.addmm(gi_rz[t], h, self.e_Hrz)).chunk(2, dim=1)
            n = torch.tanh(torch.addcmul(gi_n[t], r, torch.addmm(self.e_bhn, h, self.e_Hn)))
            h = torch.lerp(n, h, u)
        c = h
        outs = []
        for k in range(self.n_dec):
            r, u = torch.sigmoid(torch.addmm(self.d_crz[k], h, self.d_Hrz)).chunk(2, dim=1)
            n = torch.tanh(torch.addcmul(self.d_gn[k], r, torch.addmm(self.d_bhn, h, self.d_Hn)))
            h = torch.lerp(n, h, u)
            outs.append(h)
        o = torch.stack(outs, dim=1).view(B * N * self.n_dec, D)
        inc = torch.addmm(self.bo, o, self.Wo_t).view(B, N, self.cfg.T_f, 3)
        return inc.cumsum(dim=2), c.view(B, N, D)


# ------------------------------------------------------------------------------------------------
# weights
def save_weights(model: STGAT, path, extra: Optional[Dict] = None) -> str:
    """Write the model as a core.weights file of kind "stgat" (config = its STGATConfig, state
    {"model"}, meta = extra); returns its sha256. The manifest is the caller's (training.stgat)."""
    return write_weights(path, "stgat", {"model": model.state_dict()}, asdict(model.cfg), extra)


def load_weights(path=None, manifest=None, check_manifest: bool = True) -> STGAT:
    """Load an STGAT from `path` (default: the committed weights) through core.weights.read_weights.
    `manifest` (path or dict, default: the JSON next to the .pt, which must exist) gives the
    expected sha256. Raises WeightsError with a clear message for a missing/corrupt/foreign file,
    a sha256 mismatch or weights that do not fit the architecture their config names."""
    path = Path(path) if path is not None else DEFAULT_WEIGHTS
    wf = read_weights(path, "stgat", manifest=manifest, check_manifest=check_manifest, require_manifest=True,
                      what="ST-GAT weights")
    try:
        cfg = STGATConfig.from_dict(wf.config)
        model = STGAT(cfg)
        model.load_state_dict(wf.state["model"], strict=True)
    except WeightsError:
        raise
    except Exception as exc:
        raise WeightsError(f"{path}: weights do not match the ST-GAT architecture ({exc})") from exc
    model.eval()
    model.weights_file = (path, wf.sha256)     # what it was loaded from (STGATPredictor.weights_file)
    return model


# ------------------------------------------------------------------------------------------------
# numpy front end used by PredictionStage / predict-eval
class STGATPredictor:
    """Numpy front end. `predict(feats (T_h, N, 10), mask (T_h, N))` returns traj (N, T_f, 3)
    float64 [x, y, yaw] map frame (NaN rows for never-observed nodes) and the ego's c_t
    (latent_dim,) float32; `predict_batch` does the same for (B, T_h, N, ...) in one pass.
    Inference runs `FastSTGAT` (same parameters, same math, fewer ops) under inference_mode."""

    def __init__(self, model: Optional[STGAT] = None, weights=None, fast: bool = True):
        self.model = model if model is not None else load_weights(weights)
        self.model.eval()
        # (path, sha256) of the file the model was loaded from; None for a model built in memory
        self.weights_file = getattr(self.model, "weights_file", None)
        self.cfg = self.model.cfg
        self.latent_dim = self.cfg.latent_dim
        self._net = FastSTGAT(self.model) if fast else self.model

    def predict_batch(self, feats: np.ndarray, mask: np.ndarray):
        feats = np.asarray(feats)
        mask = np.asarray(mask, dtype=bool)
        if feats.ndim != 4 or feats.shape[-1] != N_FEATS or mask.shape != feats.shape[:3]:
            raise ValueError(f"want feats (B, T_h, N, {N_FEATS}) and mask (B, T_h, N), "
                             f"got {feats.shape} and {mask.shape}")
        if not mask[:, -1, 0].all():
            raise ValueError("node 0 (the ego) must be observed at the current frame")
        P = prepare(feats, mask, self.cfg.T_f, self.cfg.dt)
        with torch.inference_mode():
            res, c = self._net(torch.from_numpy(P.x), torch.from_numpy(P.pos), torch.from_numpy(P.mask))
        local = res.numpy().astype(np.float64)
        local[..., :2] += P.cv
        traj = local_to_map(local, P.ref)
        traj[~mask.any(axis=1)] = np.nan
        return traj, c.numpy()

    def predict(self, feats: np.ndarray, mask: np.ndarray):
        traj, c = self.predict_batch(np.asarray(feats)[None], np.asarray(mask)[None])
        return traj[0], c[0, 0].copy()

    def predict_graph(self, graph, T_f: Optional[int] = None):
        """core.perception.features.Graph -> (traj (N-1, T_f, 3) for the graph's rows 1.., ego latent (D,))."""
        if T_f is not None and int(T_f) != self.cfg.T_f:
            raise ValueError(f"these ST-GAT weights predict T_f={self.cfg.T_f} steps, asked for {T_f}")
        traj, c = self.predict(graph.feats, graph.mask)
        return traj[1:], c


def load_default_predictor(weights=None) -> STGATPredictor:
    """The committed weights (or `weights`, a .pt with its .json manifest beside it)."""
    return STGATPredictor(weights=weights)
