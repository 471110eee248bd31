"""What a mission will need before it runs: memory, disk and CPU time, estimated from the
scenario's sizes (issue 45: "a resource estimate before a run or sweep starts").

The estimate is a model of where a run's memory and time go, its constants measured on
this project's runs (``python benchmarks/bench_resources.py``, docs/performance.md
"Resource estimates"):

- memory: the interpreter and libraries; the belief maps (eq. 3.4: one float64 map per
  target, one set per agent with a subjective state in chapter 6, and the temporaries of
  a prediction) or the occupancy maps (chapter 5, one byte per cell and target); per cell
  the move table and the footprint table; per step the histories; with a run folder the
  replay's maps (every 0.5 s of mission time) and the belief log (one map per plan), held
  until the run's end.
- CPU: per step the agents and the belief's prediction and correction (n x N); per plan
  the planner's own cost, scaled from its measured cost at its defaults by its
  iterations, the plan's steps, the targets and the agents it plans for; the number of
  plans from the replan period and the targets' detections and losses.

It is an estimate to a factor of about two (memory) or three (time), enough to tell a
mistake (a month of CPU, 80 GiB of maps) from a run worth starting; :func:`check_fits`
refuses a run that cannot fit, before anything is written.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from ssm.planners import COMPILED, TEAM_PLANNERS
from ssm.scenario import Scenario
from ssm.validation import ConfigError

MiB = 1 << 20
GiB = 1 << 30
MAP_PERIOD_S = 0.5  # ssm.replay's: the replay keeps the maps every 0.5 s of mission time
DAY_S = 86_400.0
# the longest run refused for time alone (SSM_MAX_RUN_CPU_S overrides it): a month of one
# core is no mistake-free single mission of this model, and the estimate may be 3x off
MAX_RUN_CPU_S = 30 * DAY_S
LARGE_CPU_S = 60.0  # a run's estimate is shown before it starts from here on ...
LARGE_MEMORY = 2 * GiB  # ... or from here on

# measured (bench_resources.py): the process once its modules and kernels are loaded
_BASE = {"plain": 110 * MiB, "compiled": 175 * MiB, "jsbsim": 260 * MiB}
_PER_CELL = 700  # bytes a cell: the move table, the grid's tables ...
_PER_FOOTPRINT_CELL = 16  # ... and its footprint table's entries
_MAP_COPIES = 2.0  # a belief map set and the prediction's result while it is made
_RECORDED_COPIES = 3.0  # the replay's maps as kept, stacked and converted at the end
_STEP_BYTES = 200  # the events and histories of a step, beyond the per-target ones

_START_S = {"plain": 0.5, "compiled": 1.0, "jsbsim": 1.2}  # imports, kernels, building
_START_PER_CELL_S = 15e-6  # the grid's tables
_STEP_S = 0.3e-3  # one step of one agent: sensing, bookkeeping, the trace
_CELL_TARGET_S = 6.5e-9  # one target's belief map, one cell, one step (predict + correct)
_VEHICLE_STEP_S = {"kinematic": 0.0, "dubins": 0.05e-3, "jsbsim": 5e-3, "mavlink": 0.0}
# a plan's CPU at the planner's default iterations, 50-step plans, 5 targets (and the
# team of 3 for the team planners), measured on the case studies
_PLAN_S = {"greedy": 2e-3, "lawnmower": 0.2e-3, "fixed_pattern": 0.2e-3, "fsoa": 1.0e-3,
           "reactive": 4.3e-3, "hybrid": 66e-3, "dynamic": 33e-3, "pomcp": 14e-3}
_GREEDY_CELL_S = 0.25e-6  # the greedy plan's pass, a cell
_PLAN_TEAM_S = {("cooperative", "random"): 90e-3, ("noncooperative", "random"): 20e-3,
                ("cooperative", "evasive"): 100e-3, ("noncooperative", "evasive"): 100e-3}
_DEFAULT_ITERATIONS = {"fsoa": 150, "reactive": 150, "hybrid": 240, "dynamic": 30000,
                       ("cooperative", "random"): 900, ("cooperative", "evasive"): 30000,
                       ("noncooperative", "random"): 150, ("noncooperative", "evasive"): 1000}
# the plans a target triggers a second (in the case studies' arenas)
_EVENTS_PER_TARGET_S = {"random": 0.1, "evasive": 0.03}


@dataclass(frozen=True)
class Estimate:
    """What one mission needs; ``parts``: (what, bytes) of memory, largest first."""

    memory: int  # bytes, peak resident
    disk: int  # bytes its run folder takes (0 without one)
    cpu_s: float  # seconds of one core
    steps: int
    plans: int
    parts: tuple[tuple[str, int], ...]

    @property
    def large(self) -> bool:
        return self.cpu_s >= LARGE_CPU_S or self.memory >= LARGE_MEMORY

    def line(self) -> str:
        """One line: memory (and its largest part), disk, CPU, steps and plans."""
        what, _ = self.parts[0]
        disk = f", {size(self.disk)} of disk" if self.disk else ""
        return (f"about {size(self.memory)} of memory (most of it {what}){disk} and "
                f"{duration(self.cpu_s)} of CPU ({self.steps:,} steps, about "
                f"{self.plans:,} plans)")


def estimate(scenario: Scenario, *, recorded: bool = True) -> Estimate:
    """The memory, disk and CPU one mission of ``scenario`` needs; ``recorded``: it writes a
    run folder (the replay's maps and the belief log are kept until the end)."""
    s = scenario
    a, t = s.arena, s.targets
    N = a.nx * a.ny
    n, m, S = t.count, s.agents.count, s.time.steps
    evasive = t.kind == "evasive"
    duration_s = s.time.duration
    plans = _plans(s)
    kind = s.agents.vehicle_kind
    process = ("jsbsim" if kind == "jsbsim" else
               "compiled" if s.planner.name in COMPILED else "plain")
    base = _BASE[process]
    footprint = s.sensor.footprint ** 2  # cells of the square footprint
    subjective = s.planner.name in TEAM_PLANNERS and not math.isinf(s.agents.comm_range)
    map_sets = (1 + m) if subjective else 1
    maps = (n * N * map_sets) if evasive else int(_MAP_COPIES * n * N * 8 * map_sets)
    parts = {
        f"the {n:,} targets' {'occupancy' if evasive else 'belief'} maps of {N:,} cells"
        + (f" for each of {m} agents" if map_sets > 1 else ""): maps,
        "the interpreter and its libraries": base,
        f"the grid's tables ({N:,} cells)": N * (_PER_CELL + _PER_FOOTPRINT_CELL * footprint),
        f"the histories of {S:,} steps": (S + 1) * (25 * n + 24 * m + _STEP_BYTES),
    }
    disk = 0
    if recorded:
        frames = int(duration_s / MAP_PERIOD_S) + 1
        frame = n * N if evasive else 4 * N
        parts[f"the replay's maps ({frames:,} frames of {size(frame)})"] = int(
            _RECORDED_COPIES * frames * frame)
        if not evasive:
            parts[f"the belief log ({plans:,} plans)"] = int(2 * plans * 4 * N)
        # trace.csv, and agents.csv / targets.csv (a row per step and agent or target)
        trace = S * (70 * m + 65 * n + 20) if s.output.trace else 0
        disk = (trace + frames * (n * N // 8 if evasive else 2 * N)
                + plans * (4 * N + 600) + 100_000)
    cpu = (_START_S[process] + _START_PER_CELL_S * N
           + S * (m * (_STEP_S + _VEHICLE_STEP_S.get(kind, 0.0))
                  + _CELL_TARGET_S * n * N * map_sets / (8 if evasive else 1))
           + plans * _plan_s(s))
    ordered = tuple(sorted(parts.items(), key=lambda kv: -kv[1]))
    return Estimate(sum(parts.values()), disk, cpu, S, plans, ordered)


def _sensed(s: Scenario) -> float:
    """The agents' footprints against the arena, as in the thesis's case studies (one 5 x 5
    footprint over 25 x 25 cells: 1); at most one an agent. The targets' detections and
    losses scale with it, and (up to 1) the targets a plan monitors."""
    cells = s.arena.nx * s.arena.ny
    one = 25.0 * s.sensor.footprint ** 2 / cells
    return s.agents.count * min(1.0, one)


def _plans(s: Scenario) -> int:
    """Plans (rounds of a team) in a mission: one each replan period, and those the
    targets' detections and losses (random) or evasions (evasive) trigger, at most one a
    step and fewer as they crowd (a plan answers the events of several targets); an evader
    is seen by one agent or another, random targets by each."""
    sensed = _sensed(s) if s.targets.kind == "random" else min(1.0, _sensed(s))
    events = _EVENTS_PER_TARGET_S[s.targets.kind] * s.targets.count * sensed
    rate = 1.0 / s.planner.replan_period + events / (1.0 + 2.0 * events * s.time.dt)
    return int(min(s.time.steps, 1 + s.time.duration * rate))


def _plan_s(s: Scenario) -> float:
    """One plan's CPU: the planner's measured cost at its defaults, scaled by its
    iterations, the plan's steps, the targets it monitors and the agents it plans for."""
    name, kind = s.planner.name, s.targets.kind
    params = dict(s.planner.params)
    team = name in TEAM_PLANNERS
    if name == "greedy":  # one pass over the cells, no annealing
        return _PLAN_S["greedy"] + _GREEDY_CELL_S * s.arena.nx * s.arena.ny
    base = _PLAN_TEAM_S[name, kind] if team else _PLAN_S.get(name, 1e-3)
    monitored = max(1.0, s.targets.count * min(1.0, _sensed(s)))
    scale = (s.planner.horizon / s.time.dt) / 50.0 * (monitored / 5.0)
    default = _DEFAULT_ITERATIONS.get((name, kind) if team else name)
    if default and params.get("iterations"):
        scale *= 0.2 + 0.8 * params["iterations"] / default  # a fixed part per plan
    if params.get("samples"):
        scale *= (params["samples"] / 16.0) ** 0.25
    if name == "pomcp":  # CPU grows with the simulations (1000 by default)
        scale *= params.get("simulations", 1000) / 1000.0
    if name == "hybrid":
        scale *= math.prod(params.get("branch_samples", (8,))) / 8.0 * (
            params.get("inner_iterations", 100) / 100.0)
    if team:
        scale *= s.agents.count / 3.0
    return base * max(scale, 0.05)


def available_memory() -> int:
    """Bytes this machine can give a new process now: MemAvailable of /proc/meminfo, else the
    physical memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 1 << 62  # not known: not refused for memory


def max_run_cpu_s() -> float:
    """The longest single run allowed: SSM_MAX_RUN_CPU_S seconds of one core, or 30 days."""
    text = os.environ.get("SSM_MAX_RUN_CPU_S")
    if not text:
        return MAX_RUN_CPU_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not value > 0:
        raise ConfigError(f"SSM_MAX_RUN_CPU_S = {text!r} is not allowed; allowed: a positive "
                          "number of seconds (or unset: 30 days)")
    return value


def check_fits(need: Estimate, *, workers: int = 1, out_dir: Path | None = None,
               what: str = "this run") -> None:
    """Refuse (ConfigError, one line) a mission that cannot fit: ``workers`` of them at once
    need more memory than the machine has available, its run folder more disk than is free
    where it goes, or it would take longer than :func:`max_run_cpu_s`."""
    have = available_memory()
    if need.memory * workers > have:
        each = f" each, {workers} at once" if workers > 1 else ""
        raise ConfigError(
            f"{what} would need {size(need.memory)} of memory{each} (most of it "
            f"{need.parts[0][0]}); this machine has {size(have)} available; allowed: "
            "fewer targets, fewer or larger cells" + (", fewer workers" if workers > 1 else "")
            + " or a shorter mission")
    if out_dir is not None and need.disk:
        free = _free_disk(out_dir)
        if need.disk > free:
            raise ConfigError(
                f"{what} would write about {size(need.disk)} into {out_dir}, which has "
                f"{size(free)} free; allowed: a shorter mission, fewer targets or cells, "
                "another --out, or output.trace = false")
    limit = max_run_cpu_s()
    if need.cpu_s > limit:
        raise ConfigError(
            f"{what} would take about {duration(need.cpu_s)} of CPU ({need.steps:,} steps, "
            f"about {need.plans:,} plans); allowed: at most {duration(limit)} a mission "
            "(SSM_MAX_RUN_CPU_S); shorten the mission, lower the planner's iterations or "
            "split the study into a sweep")


def _free_disk(folder: Path) -> int:
    p = Path(folder)
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return shutil.disk_usage(p).free
    except OSError:
        return 1 << 62


def size(n: float) -> str:
    """Bytes as a person reads them: 512 B, 3.4 MiB, 2.1 GiB."""
    for unit, scale in (("TiB", 1 << 40), ("GiB", GiB), ("MiB", MiB), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{int(n)} B"


def duration(seconds: float) -> str:
    """Seconds as a person reads them: 40 s, 12 min, 3.5 h, 40 days, 3 years."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * DAY_S:
        return f"{seconds / 3600:.1f} h"
    if seconds < 730 * DAY_S:
        return f"{seconds / DAY_S:.0f} days"
    return f"{seconds / (365 * DAY_S):.0f} years"
