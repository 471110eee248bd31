"""The kernels' numba cache follows every kernel module's source (docs/decisions.md D57)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ssm.planners import jit

DECO = """from pathlib import Path
from ssm.planners.jit import cached_njit
HERE = Path(__file__).parent
kernel = cached_njit((HERE / "callee.py", HERE / "caller.py"))
"""
CALLEE = "from pkg.deco import kernel\n@kernel\ndef step():\n    return {}\n"
CALLER = """from pkg import callee
from pkg.deco import kernel
@kernel
def total():
    return callee.step() + 10
"""


def _package(root: Path) -> Path:
    pkg = root / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "deco.py").write_text(DECO)
    (pkg / "callee.py").write_text(CALLEE.format(1))
    (pkg / "caller.py").write_text(CALLER)
    return pkg


def _total(root: Path) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(root / "cache"),
           "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", "from pkg.caller import total; print(total())"],
                         cwd=root, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_editing_a_called_module_recompiles_its_callers(tmp_path):
    # plain njit(cache=True) would print 11 the second time: numba checks only caller.py
    pkg = _package(tmp_path)
    assert _total(tmp_path) == "11"
    versions = list((tmp_path / "cache").glob(f"{jit.PREFIX}*"))
    assert len(versions) == 1 and list(versions[0].rglob("*.nbi"))  # compiled and cached
    (pkg / "callee.py").write_text(CALLEE.format(2))
    assert _total(tmp_path) == "12"
    now = list((tmp_path / "cache").glob(f"{jit.PREFIX}*"))
    assert len(now) == 1 and now != versions  # the old version's cache is gone
    assert _total(tmp_path) == "12"  # and the new one loads


def test_digest_follows_names_and_contents(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    d = jit.sources_digest((a, b))
    assert jit.sources_digest((a, b)) == d
    b.write_text("y = 3\n")
    assert jit.sources_digest((a, b)) != d
    assert jit.sources_digest((b, a)) != jit.sources_digest((a, b))


def test_every_kernel_module_is_in_the_digest():
    # a module of kernels left out would bring numba's stale-cache problem back
    package = jit.HERE.parent
    users = {p for p in package.rglob("*.py") if "@kernel\n" in p.read_text()}
    assert users == set(jit.KERNEL_SOURCES)
    folder = jit.cache_dir(jit.KERNEL_SOURCES)
    assert folder.name == jit.PREFIX + jit.sources_digest(jit.KERNEL_SOURCES)


def test_cache_root_prefers_the_users_numba_dir_then_the_tree_then_the_users_cache(
        tmp_path, monkeypatch):
    monkeypatch.setattr(jit.config, "CACHE_DIR", str(tmp_path / "numba"))
    assert jit.cache_root(jit.KERNEL_SOURCES) == tmp_path / "numba"
    monkeypatch.setattr(jit.config, "CACHE_DIR", "")
    assert jit.cache_root(jit.KERNEL_SOURCES) == jit.HERE / "__pycache__"
    monkeypatch.setattr(jit, "_writable", lambda folder: False)  # a read-only install
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jit.cache_root(jit.KERNEL_SOURCES) == tmp_path / "xdg" / "ssm"
