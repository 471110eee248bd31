"""Issue 5: evasive targets in the closed loop (section 5.6.1) with the dynamic guaranteed
search and the fixed-pattern baseline."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from ssm.cli import main
from ssm.evader import ForesightEvaders
from ssm.grid import Grid
from ssm.occupancy import OccupancyMaps, occupancy_model, planned_cells, predicted_seen
from ssm.report import render_report
from ssm.runner import run_mission
from ssm.scenario import load_scenario
from ssm.simulation import MissionLoop
from ssm.store import ResultRow
from ssm.sweep import CaseTask, run_case
from ssm.validation import ConfigError
from ssm.vehicle import WaypointPath

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "examples" / "chapter5_case_study.toml"
FAST = {"planner.iterations": 300}  # a cheap dynamic planner for the loop tests


def scenario(planner="dynamic", **over):
    base = {"time.duration": 20.0, "output.figures": False, "planner.name": planner}
    if planner == "dynamic":
        base.update(FAST)
    base.update(over)
    return load_scenario(CASE, base)


def test_an_evasive_scenario_gets_the_evasive_target_model():
    from ssm.evasive_targets import EvasiveTargets
    from ssm.team import CentralPlanning

    loop = MissionLoop(scenario())
    assert isinstance(loop.targets, EvasiveTargets) and isinstance(loop.planning, CentralPlanning)
    loop.close()


@pytest.mark.parametrize("planner", ["dynamic", "fixed_pattern"])
def test_loop_runs_end_to_end(tmp_path, planner):
    res = run_mission(scenario(planner, **{"targets.speed": 2.0}), out_dir=tmp_path)
    s = res.summary
    assert s["status"] == "completed" and s["steps"] == 100
    assert s["average_uncertainty"] > 0
    assert s["average_reward"] == pytest.approx(-s["average_uncertainty"])
    assert s["replans"] >= 2 and "initial" in s["replans_by_trigger"]
    assert set(s["replans_by_trigger"]) <= {"initial", "detection", "evasion", "horizon"}
    rows = list(csv.DictReader((tmp_path / "trace.csv").open()))
    assert len(rows) == 101
    total = [int(r["uncertainty"]) for r in rows]
    assert total[0] == 5  # prior "known": each map is the target's initial cell
    assert np.mean(total[1:]) == pytest.approx(s["average_uncertainty"])
    per_target = [sum(int(r[f"target{lam}_uncertainty"]) for lam in range(5)) for r in rows]
    assert per_target == total
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").open()]
    kinds = {e["event"] for e in events}
    assert "replan" in kinds
    assert s["detections"] == sum(e["event"] == "detection" for e in events)
    assert json.loads((tmp_path / "summary.json").read_text())["average_uncertainty"] == (
        s["average_uncertainty"])


def test_random_targets_have_no_average_uncertainty():
    s = load_scenario(ROOT / "examples" / "chapter4_case_study.toml",
                      {"time.duration": 4.0, "output.figures": False})
    assert "average_uncertainty" not in run_mission(s).summary


def test_same_seed_same_trace(tmp_path):
    s = scenario(**{"time.duration": 16.0})
    run_mission(s, out_dir=tmp_path / "a")
    run_mission(s, out_dir=tmp_path / "b")
    run_mission(s, seed=7, out_dir=tmp_path / "c")
    a = (tmp_path / "a" / "trace.csv").read_bytes()
    assert a == (tmp_path / "b" / "trace.csv").read_bytes()
    assert a != (tmp_path / "c" / "trace.csv").read_bytes()


def test_the_truth_never_leaves_its_occupancy_map():
    """With the perfect sensor and kinematic vehicles the worst-case maps are sound: every
    evader is always in a cell its map allows."""
    loop = MissionLoop(scenario(**{"time.duration": 30.0, "targets.speed": 3.5}))
    loop.start()
    lam = np.arange(loop.scenario.targets.count)
    assert loop.targets.maps.maps[lam, loop.targets.true_cells].all()
    while not loop.done:
        trigger = loop.step()
        assert loop.targets.maps.maps[lam, loop.targets.true_cells].all()
        if trigger is not None:
            loop.replan(trigger)
    loop.close()


def test_prediction_is_exact_until_the_first_detection():
    """Theorem 5.4 at the loop's level: against a fixed path known to the evaders, each is
    first seen exactly when the plan's prediction first pushes its map to clear."""
    grid = Grid(20, 20, 4.0, 2)
    model = occupancy_model(grid, 2.0, 0.2)
    rng = np.random.default_rng(3)
    for trial in range(6):
        pts = rng.uniform(0, 80, size=(8, 2))
        path = WaypointPath(pts, 20.0)
        H = 300
        cells = planned_cells(grid, [path], 0.2, H)
        start = rng.choice(grid.n_cells, size=4, replace=False)
        maps = OccupancyMaps.at_cells(model, start)
        predicted = predicted_seen(maps, cells, 0)
        evaders = ForesightEvaders(model, start, rng=np.random.default_rng(trial))
        agent0 = np.array([grid.cell_at(*pts[0])])
        evaders.observe(0, grid.in_footprint(evaders.cells, agent0), agent0)
        evaders.set_pursuer_plan(0, cells)
        first = np.full(4, -1)
        for t in range(1, H + 1):
            true = evaders.move(t)
            seen = grid.in_footprint(true, cells[t - 1])
            first[(first < 0) & seen] = t
            evaders.observe(t, seen, cells[t - 1])
        expected = np.array([np.argmax(predicted[:, lam]) + 1 if predicted[:, lam].any()
                             else -1 for lam in range(4)])
        assert (first == expected).all(), (trial, first, expected)


def test_fig5_8_finding_at_small_scale():
    """Fig. 5.8 in a feasible cell (V_t = 2 m/s, n = 5, 80 m): the dynamic planner's average
    total uncertainty is below the fixed pattern's, over 10 paired seeds."""
    over = {"time.duration": 30.0, "targets.speed": 2.0}
    dyn = np.array([run_mission(scenario("dynamic", seed=s, **over)).summary[
        "average_uncertainty"] for s in range(10)])
    fixed = np.array([run_mission(scenario("fixed_pattern", seed=s, **over)).summary[
        "average_uncertainty"] for s in range(10)])
    diff = dyn - fixed
    half = 2.262 * diff.std(ddof=1) / np.sqrt(len(diff))  # Student t, 9 d.o.f., 95 %
    assert diff.mean() + half < 0, (dyn, fixed)


# ------------------------------------------------------------------ bad input


def test_evader_speed_must_be_positive():
    with pytest.raises(ConfigError, match=r"targets\.speed"):
        scenario(**{"targets.speed": -1.0})
    with pytest.raises(ConfigError, match=r"targets\.speed"):
        scenario(**{"targets.speed": 0.0})


def test_crossing_time_below_one_step_is_a_one_line_error():
    with pytest.raises(ConfigError) as exc:
        scenario(**{"targets.speed": 25.0})  # refused with the scenario, before anything runs
    msg = str(exc.value)
    assert "\n" not in msg and "below one step" in msg and "V_t <= h/dT = 20 m/s" in msg


def _variant(tmp_path, **replace) -> Path:
    text = CASE.read_text()
    for old, new in replace.items():
        text = text.replace(old, new)
    p = tmp_path / "case.toml"
    p.write_text(text)
    return p


def test_ssm_run_errors_exit_2(tmp_path, capsys):
    fast = _variant(tmp_path, **{"speed = 2.5 ": "speed = 25.0 "})
    assert main(["run", str(fast), "--out", str(tmp_path / "r1"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "below one step" in err
    infeasible = _variant(tmp_path, **{"speed = 2.5 ": "speed = 3.0 ",
                                       'name = "dynamic"': 'name = "fixed_pattern"'})
    assert main(["run", str(infeasible), "--out", str(tmp_path / "r2"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "'fixed_pattern' is infeasible" in err
    assert "recontamination" in err


def test_planners_must_fit_the_target_model():
    with pytest.raises(ConfigError, match=r"not for targets\.kind = 'evasive'"):
        scenario("greedy")
    with pytest.raises(ConfigError, match="allowed with random targets"):
        load_scenario(ROOT / "examples" / "chapter4_case_study.toml", {"planner.name": "dynamic"})



# ------------------------------------------------------------------ sweeps and reports


def _task(speed: float) -> CaseTask:
    from ssm.validation import load_toml

    doc = load_toml(CASE)
    doc["targets"]["speed"] = speed
    doc["planner"] = {"name": "fixed_pattern", "horizon": 10.0, "replan_period": 10.0}
    doc["time"]["duration"] = 4.0
    return CaseTask("k", {"targets.speed": speed}, "fixed_pattern", 0, doc, 1, (0,))


def test_an_infeasible_sweep_case_is_recorded_as_such():
    row = run_case(_task(3.0))
    assert row.status == "infeasible" and "recontamination" in row.error
    assert row.metrics == {}
    ok = run_case(_task(2.0))
    assert ok.status == "completed" and ok.metrics["average_uncertainty"] > 0


def test_report_and_plot_show_infeasible_cells(tmp_path):
    from ssm.plots import draw_figure

    exp = {"title": "t", "name": "n", "source": "s", "seed": 1, "cases": 2,
           "planners": ["dynamic", "fixed_pattern"], "metrics": ["average_uncertainty"],
           "axes": [{"name": "targets.speed", "labels": [2.0, 3.0]}], "figures": [],
           "tables": [{"name": "x", "title": "x", "metric": "average_uncertainty",
                       "rows": "planner", "columns": "targets.speed"}]}
    rows = []
    for i in range(2):
        for v in (2.0, 3.0):
            rows.append(ResultRow(f"d{v}{i}", {"targets.speed": v}, "dynamic", i, "completed",
                                  None, {"average_uncertainty": 50.0 + i}, {}))
        rows.append(ResultRow(f"f2{i}", {"targets.speed": 2.0}, "fixed_pattern", i,
                              "completed", None, {"average_uncertainty": 200.0 + i}, {}))
        rows.append(ResultRow(f"f3{i}", {"targets.speed": 3.0}, "fixed_pattern", i,
                              "infeasible", "no lane spacing prevents recontamination", {}, {}))
    text = render_report(exp, rows)
    assert "| 3.0 | fixed_pattern | 0 | infeasible |" in text
    assert "| fixed_pattern | 200 | infeasible |" in text
    assert "no lane spacing prevents recontamination" in text and "0 failed" in text
    spec = {"name": "f", "metric": "average_uncertainty", "x": "targets.speed",
            "series": "planner", "panels": [], "kind": "line", "title": ""}
    assert draw_figure(exp, rows, spec, tmp_path / "f.png").exists()


def test_ssm_run_writes_the_case_study_figures(tmp_path):
    s = scenario(**{"time.duration": 10.0, "output.figures": True})
    res = run_mission(s, out_dir=tmp_path)
    assert {"occupancy.png", "uncertainty.png"} <= set(res.summary["outputs"])
    assert (tmp_path / "occupancy.png").stat().st_size > 10_000
    # the replay's maps: every MAP_PERIOD_S from t = 0 to the end, each evader's map holding
    # as many cells as its uncertainty E (definition 3.2) says
    from ssm.replay import load_replay

    replay = load_replay(tmp_path)
    assert replay.map_times[0] == 0.0 and replay.map_times[-1] == pytest.approx(10.0)
    assert replay.maps.shape == (len(replay.map_times), s.targets.count,
                                 replay.grid.n_cells)
    steps = [replay.step_at(t) for t in replay.map_times]
    assert (replay.maps.sum(axis=2) == res.belief[steps]).all()


def test_a_sweep_with_infeasible_cells_succeeds_and_says_so(tmp_path, capsys):
    """Fig. 5.8-5.11's fixed pattern cannot run fast evaders: those cases are recorded as
    infeasible by design, so the sweep is not a failure (exit 0) and says what they are."""
    from ssm.cli import main

    exp = tmp_path / "exp.toml"
    exp.write_text(f"""
name = "infeasible"
scenario = "{ROOT / 'examples' / 'chapter5_case_study.toml'}"
seed = 3
cases = 1
planners = ["fixed_pattern"]
metrics = ["average_uncertainty"]

[set]
"time.duration" = 5.0

[axes]
"targets.speed" = [1.0, 3.0]
""")
    assert main(["sweep", str(exp), "--out", str(tmp_path / "res"), "--quiet",
                 "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "(0 failed, 1 infeasible for their planner: recorded, not flown)" in out
