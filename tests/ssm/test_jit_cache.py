"""The kernels' numba cache follows every kernel module's source (docs/decisions.md D57)."""

from __future__ import annotations

import json
import os
import re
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
    monkeypatch.setattr(jit, "writable", lambda folder: False)  # a read-only install
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jit.cache_root(jit.KERNEL_SOURCES) == tmp_path / "xdg" / "ssm"


TURN = """import sys, time
from pathlib import Path
from numba.core.registry import CPUDispatcher
from ssm.planners.jit import compile_turn
from pkg import callee, caller
HERE = Path(caller.__file__).parent
me, others = Path(sys.argv[1]), [Path(p) for p in sys.argv[2:]]
me.touch()
deadline = time.monotonic() + 120
while not all(p.exists() for p in others) and time.monotonic() < deadline:
    time.sleep(0.01)  # start together: both find the cache empty
with compile_turn("t", (HERE / "callee.py", HERE / "caller.py")):
    assert caller.total() == 11
print(sum(sum(f.stats.cache_misses.values()) for m in (callee, caller)
          for f in vars(m).values() if isinstance(f, CPUDispatcher)))
"""


def test_processes_that_start_cold_together_compile_once(tmp_path):
    # a sweep's workers: one compiles, the other waits for its turn and loads
    _package(tmp_path)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    flags = [str(tmp_path / f"started-{i}") for i in range(2)]
    procs = [subprocess.Popen([sys.executable, "-c", TURN, flags[i], flags[1 - i]], cwd=tmp_path,
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for i in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [err for _, err in outs]
    compiled = sorted(int(out.strip()) for out, _ in outs)
    assert compiled == [0, 2]  # step and total, compiled once between them
    folder = next((tmp_path / "cache").glob(f"{jit.PREFIX}*"))
    assert (folder / ".ready-t").is_file()  # later processes go through without a turn


def _warm_up_cli(*args: str, cache: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ssm.planners.warm_up", *args],
                          env={**os.environ, "NUMBA_CACHE_DIR": cache}, capture_output=True,
                          text=True, timeout=600, cwd=jit.HERE.parents[1])


MISSION = """import json
from ssm.build import run_scenario
from ssm.planners.warm_up import cache_counts
from ssm.scenario import load_scenario
s = load_scenario("examples/chapter5_case_study.toml", {
    "time.duration": 12.0, "planner.iterations": 200, "output.figures": False})
run_scenario(s, seed=3)
print(json.dumps(cache_counts()))
"""


def test_ahead_of_time_compile_leaves_nothing_for_a_run_to_compile(tmp_path):
    # what `make` does at install, for the evasive kernels (the random ones take twice as
    # long; tests/ssm/test_warm_up.py checks that the warm-up covers every planner's plans)
    cache = str(tmp_path / "cache")
    out = _warm_up_cli("evasive", cache=cache)
    assert out.returncode == 0, out.stderr
    compiled = int(re.search(r"(\d+) signatures compiled", out.stdout).group(1))
    assert compiled > 0 and "planning kernels ready" in out.stdout
    run = subprocess.run([sys.executable, "-c", MISSION], env={**os.environ,
                         "NUMBA_CACHE_DIR": cache}, capture_output=True, text=True,
                         timeout=600, cwd=jit.HERE.parents[1])
    assert run.returncode == 0, run.stderr
    loaded, compiled = json.loads(run.stdout.strip().splitlines()[-1])
    assert loaded > 0 and compiled == 0  # a mission in a new process compiled nothing


def test_ahead_of_time_compile_is_harmless_without_a_writable_cache():
    out = _warm_up_cli(cache=os.devnull + "/cache")  # under a file: not even root can write
    assert out.returncode == 0, out.stderr
    assert "cannot be written" in out.stdout and "ready" not in out.stdout
    assert _warm_up_cli("sideways", cache=os.devnull + "/cache").returncode == 2


def test_a_sweep_warms_its_workers_for_the_kinds_its_compiled_planners_plan_for():
    from ssm.experiment import load_experiment
    from ssm.sweep import compiled_kinds, tasks_for

    root = jit.HERE.parents[1] / "examples" / "experiments"
    for name, kinds in (("fig4_18", ["random"]), ("fig5_9_quick", ["evasive"]),
                        ("baselines_ch4", [])):
        exp = load_experiment(root / f"{name}.toml")
        assert compiled_kinds(tasks_for(exp, exp.case_list(1))) == kinds, name
