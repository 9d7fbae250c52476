"""The numba cache directory follows the kernels' source, so an edit can never reuse stale code."""

import os
import subprocess
import sys
import textwrap


def _cache_dir(env):
    code = textwrap.dedent("""
        import hunting_sim, numba
        from hunting_sim.flange import flange_force
        flange_force(0.009, 14.6e6, 8e-3, 1e-3)  # compile: writes the cache entry
        print(numba.config.CACHE_DIR)
    """)
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True).stdout.strip()


def test_cache_dir_is_named_by_the_source_digest(tmp_path):
    from hunting_sim.kernel_cache import kernel_sources_digest
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    d = _cache_dir(env)
    assert d == str(tmp_path / "hunting-control" / "numba" / kernel_sources_digest())
    assert any(p.suffix == ".nbi" for p in (tmp_path / "hunting-control").rglob("*"))


def test_a_users_numba_cache_dir_is_respected(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "mine"))
    assert _cache_dir(env) == str(tmp_path / "mine")


def test_digest_changes_with_any_kernel_source(tmp_path, monkeypatch):
    from hunting_sim import kernel_cache
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    monkeypatch.setattr(kernel_cache, "_kernel_sources", lambda: [a, b])
    d1 = kernel_cache.kernel_sources_digest()
    b.write_text("y = 3\n")  # a callee's file, not the caller's
    assert kernel_cache.kernel_sources_digest() != d1
