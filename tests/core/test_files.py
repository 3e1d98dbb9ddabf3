"""core/files.py: atomic writes (whole file or the old one, permissions of a plain open) and sha256."""
import hashlib
import os
import stat

import pytest

from stgat_hrl_ros.core.files import atomic_write_bytes, atomic_write_json, sha256_file


def test_atomic_write_replaces_whole_and_keeps_plain_permissions(tmp_path):
    p = tmp_path / "sub" / "x.json"
    atomic_write_json(p, {"b": 1, "a": [1, 2]})
    assert p.read_text() == '{\n  "a": [\n    1,\n    2\n  ],\n  "b": 1\n}\n'
    old = os.umask(0o022)
    try:
        atomic_write_bytes(p, b"new")
    finally:
        os.umask(old)
    assert p.read_bytes() == b"new" and stat.S_IMODE(p.stat().st_mode) == 0o644
    assert [f.name for f in p.parent.iterdir()] == ["x.json"]          # no temp file left
    assert sha256_file(p) == hashlib.sha256(b"new").hexdigest()


def test_a_failed_write_leaves_the_old_file(tmp_path):
    p = tmp_path / "x.json"
    atomic_write_bytes(p, b"old")
    with pytest.raises(TypeError, match="not JSON serialisable"):
        atomic_write_json(p, {"x": object()})
    assert p.read_bytes() == b"old" and [f.name for f in tmp_path.iterdir()] == ["x.json"]


def test_check_writable_names_what_stops_a_write(tmp_path):
    from stgat_hrl_ros.core.files import check_writable

    check_writable(tmp_path / "new" / "deeper" / "x.json")           # missing parents are created
    (tmp_path / "d").mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        check_writable(tmp_path / "d")
    (tmp_path / "f").write_text("")
    with pytest.raises(ValueError, match="f is not a directory"):
        check_writable(tmp_path / "f" / "x.json")
    if os.geteuid() != 0:       # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        with pytest.raises(ValueError, match="no write permission"):
            check_writable(ro / "x.json")
