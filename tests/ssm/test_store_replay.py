"""The thesis's reproductions are unchanged by the vehicle path model and the physical
footprint rule (D63-D66): cases of the committed stores, made on the kinematic vehicle,
replayed now give the stored metrics bit for bit; so do the vehicle path model's studies."""

from __future__ import annotations

import json
import sqlite3

import pytest

from ssm.experiment import load_experiment
from ssm.sweep import run_case, tasks_for


@pytest.mark.parametrize(("store", "planners", "n", "metric", "cell"), [
    ("fig4_18", ("reactive", "fsoa"), 3, "average_reward", {}),
    ("fig6_13", ("cooperative", "noncooperative"), 2, "average_reward", {}),
    ("fig5_8", ("dynamic",), 1, "average_uncertainty", {}),
    # evasive teams under a limited range: each pursuer replans on its own view (D50, D52)
    ("fig6_15", ("cooperative", "noncooperative"), 2, "average_uncertainty",
     {"agents.count": 2, "targets.count": 2, "targets.speed": 1.0}),
    # the vehicle path model's own studies (issue 43): their stores replay too
    ("turning_radius_path_models", ("reactive", "fsoa"), 2, "average_reward",
     {"turn_radius": 20, "path": "vehicle"}),
    # the hybrid's Python annealing loop (the shared schedule and acceptance test, D70)
    ("turning_radius_hybrid", ("hybrid",), 1, "average_reward", {"path": "vehicle"}),
    ("turning_radius_aircraft", ("reactive",), 1, "average_reward",
     {"aircraft": "aerosonde", "path": "vehicle"}),
    # chapter 5 with a turning pursuer: the evaders' forecast and the physical centres (D65)
    ("turning_radius_ch5", ("dynamic",), 1, "average_uncertainty",
     {"turn_radius": 20, "path": "vehicle"}),
    # the thesis's agile planners on the Dubins vehicle, swept again under D64 and D65
    ("fig5_9_quick", ("dynamic",), 1, "average_uncertainty", {}),
    ("turning_radius", ("reactive",), 1, "average_reward", {"turn_radius": 80}),
    # the POMCP reference planner's tree search and route (D79)
    ("anytime_ch4_pomcp", ("pomcp",), 1, "average_reward", {"effort": "1000"}),
])
def test_committed_store_cases_replay_bit_for_bit(store, planners, n, metric, cell):
    exp = load_experiment(f"examples/experiments/{store}.toml")
    con = sqlite3.connect(f"docs/results/{store}.sqlite")
    stored = {key: json.loads(m) for key, m in con.execute("select key, metrics from results")}
    con.close()
    cases = [c for c in exp.case_list(1) if c.planner in planners
             and all(c.cell.get(k) == v for k, v in cell.items())][:n]
    assert len(cases) == n
    for task in tasks_for(exp, cases):
        row = run_case(task)
        assert row.status == "completed"
        assert row.metrics[metric] == stored[task.key][metric]  # exactly
