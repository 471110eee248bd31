"""``ssm aircraft design MODEL`` through its own parser (the lead wires it into ssm/cli.py)."""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import pytest

from aircraft.design_command import add_aircraft_parser, run_aircraft
from ssm.validation import ConfigError


def _parse(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="ssm")
    add_aircraft_parser(p.add_subparsers(dest="command"))
    return p.parse_args(list(argv))


def test_design_reports_modes_margins_and_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x8.json"
    args = _parse("aircraft", "design", "skywalker_x8", "--speed", "18", "--json", str(out))
    assert args.func is run_aircraft
    assert run_aircraft(args) == 0
    text = capsys.readouterr().out
    for word in ("short_period", "phugoid", "roll", "spiral", "dutch_roll", "GM", "PM", "aileron"):
        assert word in text
    doc = json.loads(out.read_text())
    assert doc["trim"]["airspeed"] == pytest.approx(18.0, abs=0.01)
    assert all(m["gm_db"] >= 6 and m["pm_deg"] >= 45 for m in doc["margins"].values())
    # the gain schedule: designs over the cruise range 14-22 m/s and the trim's, each
    # checked, and every speed half-way between two checked on its own linearisation
    sched = doc["schedule"]
    designed = [c["speed"] for c in sched if c["designed"]]
    assert designed == pytest.approx([14.0, 16.6667, 18.0, 19.3333, 22.0], abs=1e-4)
    between = [c["speed"] for c in sched if not c["designed"]]
    assert between == pytest.approx([(a + b) / 2 for a, b in itertools.pairwise(designed)])
    assert all(c["stable"] and c["short"] == [] for c in sched)
    assert "gain schedule: designed at 14, 16.67, 18, 19.33, 22 m/s" in text
    assert text.count(" m/s between  margins met") == 4


def test_design_bad_inputs_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="unknown aircraft model 'f16'; available: aerosonde, c172p, skywalker_x8"):
        run_aircraft(_parse("aircraft", "design", "f16"))
    with pytest.raises(ConfigError, match=r"cannot trim in level flight at 9 m/s.*stall"):
        run_aircraft(_parse("aircraft", "design", "aerosonde", "--speed", "9"))
    with pytest.raises(SystemExit):
        _parse("aircraft", "design", "aerosonde", "--speed", "-3")


def test_design_json_holds_a_checkable_linear_model_poles_and_flyability(tmp_path: Path) -> None:
    """The report one can check (issue "Any fixed-wing JSBSim aircraft", item 5): the state
    space (A, B, C, D), the closed-loop poles, the stall speed and the turning radius."""
    import math

    import numpy as np

    from aircraft.models import get_spec

    out = tmp_path / "aerosonde.json"
    assert run_aircraft(_parse("aircraft", "design", "aerosonde", "--json", str(out))) == 0
    doc = json.loads(out.read_text())
    lm = doc["linear_model"]
    A, B, C, D = (np.array(lm[k]) for k in "ABCD")
    n, m = len(lm["states"]), len(lm["inputs"])
    assert A.shape == (n, n) and B.shape == (n, m) and (n, m) == (10, 4)
    assert np.array_equal(C, np.eye(n)) and not D.any()
    # the open-loop modes the report names are eigenvalues of the A it reports: of its
    # longitudinal (u, w, q, theta) and lateral (v, p, r, phi) blocks
    idx = {s: i for i, s in enumerate(lm["states"])}
    eig = np.concatenate([np.linalg.eigvals(A[np.ix_(b, b)]) for b in (
        [idx[s] for s in ("u", "w", "q", "theta")], [idx[s] for s in ("v", "p", "r", "phi")])])
    for mode in doc["modes"].values():
        lam = complex(mode["re"], mode["im"])
        assert np.abs(eig - lam).min() <= 1e-9 + 1e-9 * abs(lam), mode
    poles = np.array([complex(p["re"], p["im"]) for p in doc["closed_loop_poles"]])
    assert poles.real.max() <= 1e-6  # the closed loop has no unstable pole
    fly = doc["flyability"]
    spec = get_spec("aerosonde")
    rho = fly["air_density_kg_m3"]
    assert 1.19 < rho < 1.225  # ISA at 100 m: 1.213
    v_s = math.sqrt(2 * spec.mass * 9.80665 / (rho * spec.wing_area * spec.cl_max))
    assert fly["stall_speed_mps"] == pytest.approx(v_s, rel=1e-6)
    assert fly["stall_speed_in_turn_mps"] == pytest.approx(v_s * math.sqrt(math.sqrt(2)), rel=1e-6)
    v = doc["trim"]["airspeed"]
    assert fly["stall_speed_in_turn_mps"] < v
    assert fly["turn_radius_formula_m"] == pytest.approx(v**2 / 9.80665, rel=1e-6)  # tan 45 deg
    assert 0.95 <= fly["turn_radius_measured_m"] / fly["turn_radius_formula_m"] <= 1.15


def test_list_names_every_model_with_its_envelope(capsys: pytest.CaptureFixture[str]) -> None:
    import math

    from aircraft.models import available_models, get_spec

    args = _parse("aircraft", "list")
    assert run_aircraft is not args.func and args.func(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1].startswith("search path SSM_AIRCRAFT_PATH: ")
    rows = {line.split()[0]: line.split() for line in lines[1:-1]}
    assert sorted(rows) == sorted(available_models())
    for name, cols in rows.items():
        s = get_spec(name)
        cruise, _, bank, stall, r_min = (float(c) if "-" not in c else c for c in cols[1:6])
        assert cruise == pytest.approx(s.cruise_speed, abs=0.05)
        assert bank == pytest.approx(math.degrees(s.bank_limit), abs=0.5)
        assert stall == pytest.approx(math.sqrt(2 * s.mass * 9.80665 / (1.225 * s.wing_area
                                                                         * s.cl_max)), abs=0.06)
        assert r_min == pytest.approx(s.cruise_speed**2 / (9.80665 * math.tan(s.bank_limit)),
                                      abs=0.06)
