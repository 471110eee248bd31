"""Issue 8 must-shows through the scenario wiring (ssm/build.py) and the CLI:

- a whole (short) chapter 4 mission with a JSBSim Aerosonde in the loop runs end to end
  through `ssm run` and writes its run folder and summary;
- an impossible speed for the model is one clear line on stderr and exit code 2;
- a fault *during* a mission ends it with status ``vehicle_fault`` in summary.json and a
  ``vehicle_fault`` event, and a sweep records such a case and goes on.

The in-flight fault is provoked honestly: the Aerosonde trims in level flight down to about
15.9 m/s (1-g stall 15.6 m/s), so a scenario at 16.5 m/s builds, but its stall speed in the
45 deg bank the guidance commands for a turn is 15.6 / sqrt(cos 45 deg) = 18.5 m/s: the
first turn of the plan stalls it.
"""

import json
import tomllib
from pathlib import Path

import pytest

from ssm.cli import main
from ssm.scenario import apply_overrides, load_toml

ROOT = Path(__file__).resolve().parents[2]
AEROSONDE = ROOT / "examples" / "chapter4_aerosonde.toml"


def scenario_file(tmp_path: Path, **over) -> Path:
    doc = apply_overrides(load_toml(AEROSONDE), over)
    path = tmp_path / "scenario.toml"
    path.write_text(_toml(doc))
    tomllib.loads(path.read_text())  # well-formed
    return path


def _toml(doc: dict) -> str:
    lines = []
    for key, value in doc.items():
        if not isinstance(value, dict):
            lines.append(f"{key} = {json.dumps(value)}")
    for table, body in doc.items():
        if isinstance(body, dict):
            lines.append(f"[{table}]")
            lines += [f"{k} = {json.dumps(v)}" for k, v in body.items()]
    return "\n".join(lines) + "\n"


def test_the_aerosonde_scenario_is_the_scaled_case_study():
    doc = load_toml(AEROSONDE)
    a, t, p = doc["arena"], doc["time"], doc["planner"]
    v = doc["agents"]["speed"]
    assert a["cell_size"] == pytest.approx(v * t["dt"])  # one cell per step
    assert (a["width"] / a["cell_size"], t["duration"] / t["dt"]) == (25, 1000)
    assert (p["horizon"] / t["dt"], p["replan_period"] / t["dt"]) == (50, 25)


def test_a_chapter4_mission_with_the_aerosonde_runs_end_to_end(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", str(AEROSONDE), "--duration", "20", "--out", str(out), "--quiet",
                 "--no-figures"])
    assert code == 0
    assert "jsbsim:aerosonde" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["error"] is None
    assert summary["vehicle"] == "jsbsim:aerosonde"
    assert summary["sim_time_s"] == pytest.approx(20.0) and summary["steps"] == 25
    assert summary["replans"] >= 1
    rows = (out / "trace.csv").read_text().splitlines()
    assert len(rows) >= 25


@pytest.mark.parametrize("speed", [5.0, 100.0])
def test_an_impossible_speed_is_one_line_and_exit_code_2(tmp_path, capsys, speed):
    path = scenario_file(tmp_path, **{"agents.speed": speed})
    code = main(["run", str(path), "--duration", "8", "--out", str(tmp_path / "run"),
                 "--quiet"])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    line = lines[0]
    assert line.startswith("ssm: error: agents.speed = ")
    assert "jsbsim:aerosonde" in line and "cannot trim" in line
    assert ("stall speed" in line) if speed < 10 else ("cruise range" in line)
    assert not (tmp_path / "run").exists()


def test_a_stall_during_the_mission_ends_it_with_status_vehicle_fault(tmp_path, capsys):
    path = scenario_file(tmp_path, **{"agents.speed": 16.5})
    out = tmp_path / "run"
    code = main(["run", str(path), "--duration", "40", "--out", str(out), "--quiet",
                 "--no-figures"])
    assert code == 1  # the mission ran but did not complete
    assert "vehicle_fault: stall" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "vehicle_fault"
    assert summary["error"].startswith("stall: ") and "angle of attack" in summary["error"]
    assert summary["sim_time_s"] < 40.0
    events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    faults = [e for e in events if e["event"] == "vehicle_fault"]
    assert len(faults) == 1 and faults[0]["kind"] == "stall"
    # the event's time is the fault's, as its message says (it was the end of the step
    # being flown), inside the step after the last completed one (sim_time_s)
    said = float(faults[0]["message"].split(" at t = ")[1].split(" s:")[0])
    assert faults[0]["t"] == pytest.approx(said, abs=0.005)
    assert summary["sim_time_s"] < faults[0]["t"] <= summary["sim_time_s"] + 0.8


def test_a_sweep_records_the_stalled_case_and_goes_on():
    import numpy as np

    from ssm.sweep import CaseTask, run_case

    doc = apply_overrides(load_toml(AEROSONDE), {"agents.speed": 16.5, "time.duration": 40.0})
    task = CaseTask("k", {}, "greedy", 0, doc, 1, (0,))
    row = run_case(task)
    assert row.status == "vehicle_fault" and row.error.startswith("stall: ")
    assert np.isfinite(row.metrics["average_reward"])
