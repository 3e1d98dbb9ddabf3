"""ST-GAT: masking, invariance, fast path, weight files (training: tests/training/test_stgat_training.py)."""
import hashlib
import io
import json
import pickle

import numpy as np
import pytest
import torch

from stgat_hrl_ros.core.prediction.stgat import (
    DEFAULT_MANIFEST,
    DEFAULT_WEIGHTS,
    STGAT,
    FastSTGAT,
    STGATConfig,
    STGATPredictor,
    WeightsError,
    load_weights,
    prepare,
    save_weights,
    to_frame,
)

torch.set_num_threads(1)


def _random_model(seed=0):
    torch.manual_seed(seed)
    m = STGAT(STGATConfig())
    with torch.no_grad():
        for p in m.parameters():      # the head starts at zero (= CV); make every path matter
            p.add_(torch.randn_like(p) * 0.2)
    return m.eval()


def _scene(N=7, T=10, seed=1):
    rng = np.random.default_rng(seed)
    f = np.zeros((T, N, 10))
    x0, y0 = rng.uniform(-30, 30, N), rng.uniform(-30, 30, N)
    yaw0, v, w = rng.uniform(-np.pi, np.pi, N), rng.uniform(2, 10, N), rng.uniform(-0.3, 0.3, N)
    for k in range(T):
        tt = (k - T + 1) * 0.1
        yaw = yaw0 + w * tt
        f[k, :, 0] = x0 + v * np.cos(yaw) * tt
        f[k, :, 1] = y0 + v * np.sin(yaw) * tt
        f[k, :, 2] = yaw
        f[k, :, 3], f[k, :, 4] = v * np.cos(yaw), v * np.sin(yaw)
        f[k, :, 5], f[k, :, 6] = rng.normal(0, 0.5, N), rng.normal(0, 0.5, N)
        f[k, :, 7], f[k, :, 8] = -w * np.sin(yaw), w * np.cos(yaw)
        f[k, :, 9] = rng.integers(-1, 2, N)
    m = rng.random((T, N)) > 0.2
    m[:, 0] = True
    m[-1, 1:4] = True
    return f, m


@pytest.fixture(scope="module")
def model():
    return _random_model()


def test_absent_vehicle_has_no_influence(model):
    f, m = _scene()
    m[:, 5] = False                    # vehicle 5 never observed: a padding row
    pred = STGATPredictor(model)
    base, lat = pred.predict(f, m)
    g = f.copy()
    g[:, 5] = np.random.default_rng(3).normal(0, 50, (10, 10))
    out, lat2 = pred.predict(g, m)
    keep = [i for i in range(f.shape[1]) if i != 5]
    np.testing.assert_array_equal(out[keep], base[keep])
    np.testing.assert_array_equal(lat2, lat)
    assert np.isnan(out[5]).all()
    # the eager network too (not just the fast path), and NaN in masked entries is never read
    g[:, 5] = np.nan
    P1, P2 = prepare(f[None], m[None]), prepare(g[None], m[None])
    with torch.no_grad():
        r1, c1 = model(*(torch.from_numpy(a) for a in (P1.x, P1.pos, P1.mask)))
        r2, c2 = model(*(torch.from_numpy(a) for a in (P2.x, P2.pos, P2.mask)))
    torch.testing.assert_close(r1[:, keep], r2[:, keep], rtol=0, atol=0)
    torch.testing.assert_close(c1[:, keep], c2[:, keep], rtol=0, atol=0)


def test_masked_frames_of_a_present_vehicle_are_not_read(model):
    f, m = _scene()
    m[:4, 2] = False
    pred = STGATPredictor(model)
    base, _ = pred.predict(f, m)
    g = f.copy()
    g[:4, 2] = 1e3
    out, _ = pred.predict(g, m)
    np.testing.assert_array_equal(out, base)


def test_padding_rows_do_not_change_predictions(model):
    f, m = _scene(N=5)
    pred = STGATPredictor(model)
    a, la = pred.predict(f, m)
    fp = np.concatenate([f, np.zeros((10, 4, 10))], axis=1)
    mp = np.concatenate([m, np.zeros((10, 4), bool)], axis=1)
    b, lb = pred.predict(fp, mp)
    np.testing.assert_allclose(b[:5], a, atol=1e-4)
    np.testing.assert_allclose(lb, la, atol=1e-5)


def _transform(f, th, tx, ty):
    c, s = np.cos(th), np.sin(th)
    g = f.copy()
    for i, j in ((0, 1), (3, 4), (5, 6), (7, 8)):
        g[..., i] = c * f[..., i] - s * f[..., j]
        g[..., j] = s * f[..., i] + c * f[..., j]
    g[..., 0] += tx
    g[..., 1] += ty
    g[..., 2] = f[..., 2] + th
    return g


@pytest.mark.parametrize("th,tx,ty", [(0.9, 120.0, -40.0), (-2.5, -3.0, 500.0), (np.pi, 0.0, 0.0)])
def test_rotation_translation_invariance(model, th, tx, ty):
    f, m = _scene()
    pred = STGATPredictor(model)
    a, la = pred.predict(f, m)
    b, lb = pred.predict(_transform(f, th, tx, ty), m)
    a_t = _transform(np.concatenate([a, np.zeros(a.shape[:-1] + (7,))], -1), th, tx, ty)[..., :3]
    np.testing.assert_allclose(b[..., :2], a_t[..., :2], atol=2e-3)
    dyaw = np.angle(np.exp(1j * (b[..., 2] - a_t[..., 2])))
    assert np.abs(dyaw).max() < 1e-4
    np.testing.assert_allclose(lb, la, atol=1e-4)


def test_ego_frame_matches_features_to_ego_frame():
    from stgat_hrl_ros.core.perception.features import to_ego_frame

    f, m = _scene()
    pose = f[-1, 0, :3]
    np.testing.assert_allclose(to_frame(f, pose), to_ego_frame(f, pose), atol=1e-12)
    P = prepare(f[None], m[None])
    eg = to_ego_frame(f, pose, mask=m)
    np.testing.assert_allclose(P.pos[0][m], eg[..., :2][m], atol=1e-4)
    np.testing.assert_allclose(P.x[0, ..., 2:8][m], eg[..., 3:9][m], atol=1e-5)


def test_fast_path_matches_network(model):
    f = np.stack([_scene(seed=s)[0] for s in range(3)])
    m = np.stack([_scene(seed=s)[1] for s in range(3)])
    P = prepare(f, m)
    args = [torch.from_numpy(a) for a in (P.x, P.pos, P.mask)]
    with torch.no_grad():
        r1, c1 = model(*args)
    r2, c2 = FastSTGAT(model)(*args)
    torch.testing.assert_close(r2, r1, atol=1e-3, rtol=1e-3)
    torch.testing.assert_close(c2, c1, atol=1e-4, rtol=1e-4)


def test_batch_equals_single_frames(model):
    pred = STGATPredictor(model)
    scenes = [_scene(seed=s) for s in range(3)]
    tb, cb = pred.predict_batch(np.stack([s[0] for s in scenes]), np.stack([s[1] for s in scenes]))
    for i, (f, m) in enumerate(scenes):
        t, c = pred.predict(f, m)
        np.testing.assert_allclose(tb[i], t, atol=1e-4)
        np.testing.assert_allclose(cb[i, 0], c, atol=1e-5)
    assert cb.shape[-1] == model.cfg.latent_dim


def test_untrained_net_is_constant_velocity():
    from stgat_hrl_ros.core.prediction.kinematic import predict_cv

    f, m = _scene()
    m[-1] = True
    traj, _ = STGATPredictor(STGAT()).predict(f, m)
    np.testing.assert_allclose(traj[..., :2], predict_cv(f, m)[..., :2], atol=1e-4)


def _saved(tmp_path):
    m = STGAT()
    sha = save_weights(m, tmp_path / "a.pt")
    (tmp_path / "a.json").write_text(json.dumps({"sha256": sha}))
    return tmp_path / "a.pt", sha


def test_corrupt_weights_are_refused(tmp_path):
    path, sha = _saved(tmp_path)
    load_weights(path)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(WeightsError, match="sha256"):
        load_weights(path)
    # a truncated file whose manifest was updated to match: the loader itself must refuse
    cut = bytes(data[: len(data) // 2])
    path.write_bytes(cut)
    (tmp_path / "a.json").write_text(json.dumps({"sha256": hashlib.sha256(cut).hexdigest()}))
    with pytest.raises(WeightsError, match="not a loadable"):
        load_weights(path)
    path.write_bytes(b"not a torch file at all")
    with pytest.raises(WeightsError, match="not a loadable"):
        load_weights(path, check_manifest=False)
    with pytest.raises(WeightsError, match="not found"):
        load_weights(tmp_path / "missing.pt")


def test_foreign_and_unsafe_files_are_refused(tmp_path):
    p = tmp_path / "foreign.pt"
    torch.save({"weight": torch.zeros(3)}, p)
    with pytest.raises(WeightsError, match="not an ST-GAT weights file"):
        load_weights(p, check_manifest=False)
    blob = torch.load(DEFAULT_WEIGHTS, weights_only=True) if DEFAULT_WEIGHTS.exists() else None
    if blob is not None:
        blob["config"]["d_model"] = 48           # architecture mismatch
        torch.save(blob, p)
        with pytest.raises(WeightsError, match="do not match"):
            load_weights(p, check_manifest=False)

    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    buf = io.BytesIO()
    torch.save({"format": "stgat_hrl_ros.stgat/1", "x": Evil()}, buf, pickle_module=pickle)
    p.write_bytes(buf.getvalue())
    with pytest.raises(WeightsError, match="not a loadable"):
        load_weights(p, check_manifest=False)


def test_committed_weights_load_and_match_manifest():
    assert DEFAULT_WEIGHTS.exists() and DEFAULT_MANIFEST.exists()
    man = json.loads(DEFAULT_MANIFEST.read_text())
    assert hashlib.sha256(DEFAULT_WEIGHTS.read_bytes()).hexdigest() == man["sha256"]
    assert DEFAULT_WEIGHTS.stat().st_size < 5 * 1024 * 1024
    m = load_weights()
    assert man["config"]["latent_dim"] == m.cfg.latent_dim
    f, msk = _scene()
    traj, lat = STGATPredictor(m).predict(f, msk)
    assert traj.shape == (f.shape[1], m.cfg.T_f, 3) and lat.shape == (m.cfg.latent_dim,)
    assert np.isfinite(traj).all()
