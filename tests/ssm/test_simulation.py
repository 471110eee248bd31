import csv
import json
from pathlib import Path

import numpy as np
import pytest

from ssm.cli import main
from ssm.runner import run_mission
from ssm.scenario import load_scenario
from ssm.vehicle import KinematicVehicle, VehicleFault

ROOT = Path(__file__).resolve().parents[2]
CASE_STUDY = ROOT / "examples" / "chapter4_case_study.toml"


def scenario(**over):
    base = {"time.duration": 60.0, "output.figures": False}
    base.update(over)
    return load_scenario(CASE_STUDY, base)


def read_trace(path: Path) -> list[dict]:
    with (path / "trace.csv").open() as f:
        return list(csv.DictReader(f))


def test_same_seed_same_trace_different_seed_differs(tmp_path):
    s = scenario()
    run_mission(s, out_dir=tmp_path / "a")
    run_mission(s, out_dir=tmp_path / "b")
    run_mission(s, seed=2, out_dir=tmp_path / "c")
    a = (tmp_path / "a" / "trace.csv").read_bytes()
    assert a == (tmp_path / "b" / "trace.csv").read_bytes()
    assert a != (tmp_path / "c" / "trace.csv").read_bytes()


def test_summary_agrees_with_the_trace_and_events(tmp_path):
    res = run_mission(scenario(), out_dir=tmp_path)
    rows = read_trace(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert len(rows) == 301  # t = 0 and 300 steps of 0.2 s
    rewards = np.array([float(r["reward"]) for r in rows])
    assert summary["average_reward"] == pytest.approx(rewards[1:].mean(), abs=1e-6)
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    kinds = [e["event"] for e in events]
    assert summary["detections"] == kinds.count("detection")
    assert summary["losses"] == kinds.count("loss")
    assert summary["replans"] == kinds.count("replan") == summary["planning_time_s"]["count"]
    # the planner's CPU time: positive, never more than the wall time it took
    replans = [e for e in events if e["event"] == "replan"]
    assert all(0 < e["planning_cpu_s"] <= e["planning_time_s"] + 1e-5 for e in replans)
    assert summary["planning_cpu_s"]["mean"] == pytest.approx(
        np.mean([e["planning_cpu_s"] for e in replans]))
    # every change of a known flag in the trace is explained by an event at that time
    for lam in range(5):
        flags = [r[f"target{lam}_known"] for r in rows]
        for prev, cur, row in zip(flags, flags[1:], rows[1:]):
            if prev != cur:
                want = "detection" if cur == "1" else "loss"
                t = float(row["t"])
                assert any(e["event"] == want and e["target"] == lam and
                           abs(e["t"] - t) < 1e-9 for e in events)
    # reward = sum of beliefs of known targets, each in [0, 1]
    for r in rows:
        b = [float(r[f"target{lam}_belief"]) for lam in range(5) if r[f"target{lam}_known"] == "1"]
        assert all(0.0 <= x <= 1.0 + 1e-9 for x in b)
        assert float(r["reward"]) == pytest.approx(sum(b), abs=1e-5)
    assert res.summary["status"] == "completed"


def test_the_loop_plans_at_every_step_but_the_last(tmp_path):
    # T_p = dT asks for a plan at every step; the last step's would never be flown
    res = run_mission(scenario(**{"time.duration": 10.0, "planner.replan_period": 0.2}),
                      out_dir=tmp_path)
    times = [e["t"] for e in map(json.loads, (tmp_path / "events.jsonl").open())
             if e["event"] == "replan"]
    assert times == pytest.approx([0.2 * k for k in range(50)])
    assert res.summary["replans"] == 50


def test_targets_move_the_same_whatever_the_planner(tmp_path):
    run_mission(scenario(), out_dir=tmp_path / "g")
    run_mission(scenario(**{"planner.name": "lawnmower"}), out_dir=tmp_path / "l")
    g, lm = read_trace(tmp_path / "g"), read_trace(tmp_path / "l")
    cols = [f"target{lam}_{ax}" for lam in range(5) for ax in "ij"]
    assert [[r[c] for c in cols] for r in g] == [[r[c] for c in cols] for r in lm]
    assert [r["agent0_x"] for r in g] != [r["agent0_x"] for r in lm]


def test_the_vehicle_flies_at_speed_and_the_footprint_finds_targets(tmp_path):
    res = run_mission(scenario(**{"time.duration": 200.0}), out_dir=None)
    assert res.summary["targets_detected"] >= 3
    assert res.summary["average_reward"] > 0.5
    step = np.hypot(*np.diff(res.poses[:, 0, :2], axis=0).T)
    assert step.max() <= 20.0 * 0.2 + 1e-9


def test_imperfect_sensor_run_reports_false_detections():
    s = scenario(**{"sensor.model": "imperfect", "time.duration": 200.0})
    res = run_mission(s)
    assert res.summary["status"] == "completed"
    assert res.summary["detections"] > 0


class FaultyVehicle(KinematicVehicle):
    def advance(self, dt):
        if self.state.time >= 1.0:
            raise VehicleFault("stall", "airspeed 8.1 m/s below the stall speed 10.0 m/s")
        return super().advance(dt)


def test_a_vehicle_fault_ends_the_run_with_a_clear_error(tmp_path):
    res = run_mission(scenario(), vehicles=[FaultyVehicle(20.0)], out_dir=tmp_path)
    s = res.summary
    assert s["status"] == "vehicle_fault"
    assert s["error"] == "stall: airspeed 8.1 m/s below the stall speed 10.0 m/s"
    assert s["steps"] == 5
    events = (tmp_path / "events.jsonl").read_text()
    assert '"event": "vehicle_fault"' in events


def test_cli_run_writes_the_run_folder_with_figures(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", str(CASE_STUDY), "--duration", "20", "--seed", "4", "--out", str(out),
                 "--quiet"])
    assert code == 0
    text = capsys.readouterr().out
    assert "average reward" in text and str(out) in text
    for name in ("trace.csv", "events.jsonl", "summary.json", "arena.png", "belief.png"):
        assert (out / name).stat().st_size > 0
    assert (out / "arena.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 4 and summary["sim_time_s"] == pytest.approx(20.0)


def test_known_prior_starts_with_every_target_known_at_its_true_cell():
    from ssm.scenario import apply_overrides, load_toml, scenario_from_dict
    from ssm.simulation import MissionLoop

    doc = apply_overrides(load_toml(CASE_STUDY), {"targets.prior": "known", "time.duration": 1.0})
    loop = MissionLoop(scenario_from_dict(doc), seed=4)
    assert loop.targets.tracks.known.all()
    np.testing.assert_array_equal(loop.targets.tracks.x_hat, loop.targets.true_cells)
    np.testing.assert_allclose(loop.targets.maps.p.sum(axis=0), 1.0)
    assert loop.targets.maps.p[loop.targets.true_cells, np.arange(len(loop.targets.true_cells))].min() == 1.0
