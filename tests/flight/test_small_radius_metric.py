"""Issue 7 must-show: with r_c -> 0 the Dubins vehicle's mission metric matches the kinematic
vehicle's within confidence bounds.

A single mission cannot show it: after a few detections the replans of two missions that
differ by centimetres diverge (the flown tracks sense slightly different cells at slightly
different times), so the comparison is statistical. Twelve paired seeds of a 60 s chapter 4
greedy mission (same targets, same start in each pair), once on the kinematic vehicle and
once on the Dubins vehicle with r_c = 0.01 m, both built from the scenario by ssm.build as
`ssm run` does. The 95 % Student-t interval of the paired difference of average reward must
contain 0 and lie within +-10 % of the kinematic mean. As a check that the comparison has
the power to see a real effect, r_c = 80 m (a turning circle wider than the 100 m arena) on
the same seeds must lose reward with its interval excluding 0.
"""

from pathlib import Path

import numpy as np
import pytest

from ssm.build import make_vehicles
from ssm.runner import run_mission
from ssm.scenario import load_scenario
from ssm.stats import mean_ci

ROOT = Path(__file__).resolve().parents[2]
CASE_STUDY = ROOT / "examples" / "chapter4_case_study.toml"
SEEDS = range(12)
BASE = {"time.duration": 60.0, "planner.name": "greedy", "output.figures": False,
        "output.trace": False}
TOLERANCE = 0.10  # of the kinematic mean average reward


def rewards(**over) -> np.ndarray:
    scenario = load_scenario(CASE_STUDY, {**BASE, **over})
    out = []
    for seed in SEEDS:
        summary = run_mission(scenario, seed=seed, vehicles=make_vehicles(scenario)).summary
        assert summary["status"] == "completed", summary["error"]
        out.append(summary["average_reward"])
    return np.array(out)


@pytest.fixture(scope="module")
def kinematic() -> np.ndarray:
    return rewards(**{"agents.vehicle": "kinematic"})


def test_dubins_with_a_vanishing_radius_matches_the_kinematic_metric(kinematic):
    dubins = rewards(**{"agents.vehicle": "dubins", "agents.turn_radius": 0.01})
    diff = mean_ci(dubins - kinematic)
    tol = TOLERANCE * kinematic.mean()
    assert diff.low <= 0.0 <= diff.high, diff
    assert -tol <= diff.low and diff.high <= tol, (diff, tol)


def test_the_comparison_sees_a_real_turning_radius_effect(kinematic):
    wide = rewards(**{"agents.vehicle": "dubins", "agents.turn_radius": 80.0})
    diff = mean_ci(wide - kinematic)
    assert diff.high < 0.0, diff
