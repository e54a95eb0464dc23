"""The guard against stale Numba caches (humanlike._jit.drop_stale_kernel_caches)."""

from __future__ import annotations

import os

from humanlike._jit import drop_stale_kernel_caches


def _cache(root, name="kern.f-3.py311"):
    d = root / "__pycache__"
    d.mkdir(exist_ok=True)
    for ext in (".nbi", ".nbc"):
        (d / f"{name}{ext}").write_bytes(b"x")
    return d / f"{name}.nbi"


def _touch(path, text):
    """Rewrite ``path`` with a strictly newer modification time."""
    st = path.stat()
    path.write_text(text)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))


def test_caches_go_when_a_kernel_module_changes_and_stay_otherwise(tmp_path):
    kern = tmp_path / "kern.py"
    kern.write_text("@kernel\ndef f(x):\n    return x\n")
    plain = tmp_path / "plain.py"
    plain.write_text("X = 1\n")
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "other.py").write_text("@kernel\ndef g(x):\n    return x\n")

    # no stamp yet but caches: nobody knows what they were compiled from
    c = _cache(tmp_path)
    assert drop_stale_kernel_caches(tmp_path)
    assert not c.exists()
    c = _cache(tmp_path)
    c_sub = _cache(sub, "other.g-1.py311")
    assert not drop_stale_kernel_caches(tmp_path)  # nothing changed
    assert c.exists() and c_sub.exists()

    _touch(plain, "X = 2\n")  # a module without kernels: caches stay
    assert not drop_stale_kernel_caches(tmp_path)
    assert c.exists()

    _touch(kern, "@kernel\ndef f(x):\n    return 2 * x\n")  # a kernel module: all caches go
    assert drop_stale_kernel_caches(tmp_path)
    assert not c.exists() and not c_sub.exists()
    assert not (tmp_path / "__pycache__" / "kern.f-3.py311.nbc").exists()

    c = _cache(tmp_path)
    _touch(plain, "@kernel\ndef h(x):\n    return x\n")  # a module that gains a kernel
    assert drop_stale_kernel_caches(tmp_path)
    assert not c.exists()

    c = _cache(tmp_path)
    (sub / "other.py").unlink()  # a kernel module removed
    assert drop_stale_kernel_caches(tmp_path)
    assert not c.exists()


def test_a_corrupt_stamp_counts_as_no_stamp(tmp_path):
    (tmp_path / "kern.py").write_text("@kernel\ndef f(x):\n    return x\n")
    c = _cache(tmp_path)
    (tmp_path / "__pycache__" / "kernel_sources.json").write_text("{not json")
    assert drop_stale_kernel_caches(tmp_path)
    assert not c.exists()
    c = _cache(tmp_path)
    assert not drop_stale_kernel_caches(tmp_path)
    assert c.exists()
