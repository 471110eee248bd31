"""The planning kernels are compiled (or loaded from numba's cache) when the planner is made,
never inside a timed plan: each case runs in a fresh interpreter, where nothing is compiled
yet, so a kernel the warm-up missed shows up as a signature a plan added."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

PROBE = """
import json, sys
from numba.core.registry import CPUDispatcher
from ssm.build import make_vehicles
from ssm.planners import curve_kernels, evasive_kernels, kernels, pomcp_kernels
from ssm.scenario import load_scenario
from ssm.simulation import MissionLoop

def compiled():
    return {f"{m.__name__}.{k}": len(v.signatures)
            for m in (kernels, evasive_kernels, curve_kernels, pomcp_kernels)
            for k, v in vars(m).items() if isinstance(v, CPUDispatcher) and v.signatures}

fresh = compiled()
over = json.loads(sys.argv[2])
scenario = load_scenario(sys.argv[1], over)
loop = MissionLoop(scenario, seed=1, vehicles=make_vehicles(scenario))
made = compiled()
loop.start()
plans = 1
for _ in range(15):
    if (trigger := loop.step()) and not loop.done:
        loop.replan(trigger)
        plans += 1
after = compiled()
print(json.dumps({"fresh": fresh, "made": made, "plans": plans,
                  "added": {k: v for k, v in after.items() if made.get(k) != v}}))
"""


@pytest.mark.parametrize(("scenario", "planner", "kernel"), [
    ("chapter5_case_study", "dynamic", "evasive_kernels.anneal_dynamic"),
    ("chapter6_evasive_case_study", "cooperative", "evasive_kernels.anneal_dynamic"),
    ("chapter6_evasive_case_study", "noncooperative", "evasive_kernels.anneal_dynamic"),
    ("chapter6_random_case_study", "cooperative", "kernels.anneal_joint"),
    ("chapter4_case_study", "hybrid", "kernels.anneal"),
    ("chapter4_case_study", "reactive", "kernels.anneal"),
    ("chapter4_case_study", "fsoa", "kernels.anneal"),
    ("chapter4_case_study", "pomcp", "pomcp_kernels.search"),
    ("chapter6_random_case_study", "noncooperative", "kernels.anneal"),
    ("chapter4_case_study", "fsoa dubins", "kernels.flights"),
    ("chapter4_case_study", "reactive dubins", "kernels.flights"),
    ("chapter4_case_study", "hybrid dubins", "kernels.flights"),
    ("chapter6_random_case_study", "cooperative dubins", "kernels.flights"),
    ("chapter5_case_study", "dynamic dubins", "evasive_kernels.anneal_dynamic"),
    ("chapter6_evasive_case_study", "cooperative dubins", "evasive_kernels.anneal_dynamic"),
])
def test_no_plan_compiles_a_kernel(scenario, planner, kernel):
    """" dubins": the Dubins vehicle with r_c = 20 m, planned with the vehicle path model."""
    planner, _, dubins = planner.partition(" ")
    effort = "planner.simulations" if planner == "pomcp" else "planner.iterations"
    over = {"planner.name": planner, effort: 50, "output.figures": False}
    if dubins:
        over |= {"agents.vehicle": "dubins", "agents.turn_radius": 20.0}
    if planner in ("dynamic", "hybrid"):
        over["agents.count"] = 1
    out = subprocess.run(
        [sys.executable, "-c", PROBE, str(ROOT / "examples" / f"{scenario}.toml"),
         json.dumps(over)],
        capture_output=True, text=True, check=True, cwd=ROOT, timeout=600)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["fresh"] == {}  # a fresh interpreter: the check below can fail
    assert f"ssm.planners.{kernel}" in result["made"], result["made"]
    assert result["plans"] >= 1
    assert result["added"] == {}, f"compiled inside a plan: {result['added']}"
