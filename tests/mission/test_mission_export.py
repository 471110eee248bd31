"""``ssm export`` (mission.commands): a run folder or a plan file to WPL, .plan and GeoJSON."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
from mission_testkit import REPO
from pymavlink import mavwp

from mission.commands import add_export_parser, add_serve_parser, flown_route
from mission.qgc_plan import validate_plan
from mission.wpl import read_wpl
from ssm.build import fly_vehicle


def _cli(*argv: str) -> int:
    p = argparse.ArgumentParser(prog="ssm")
    sub = p.add_subparsers()
    add_export_parser(sub).set_defaults(resolve_vehicle=fly_vehicle)
    add_serve_parser(sub)
    args = p.parse_args(list(argv))
    return args.func(args)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from ssm.runner import run_mission
    from ssm.scenario import load_scenario

    out = tmp_path_factory.mktemp("run")
    sc = load_scenario(
        REPO / "examples" / "chapter4_case_study.toml",
        {"time.duration": 20.0, "output.figures": False},
    )
    run_mission(sc, out_dir=out)
    return out


def test_export_a_run_in_every_format(run_dir, capsys):
    for fmt in ("wpl", "plan", "geojson"):
        assert _cli("export", str(run_dir), "--format", fmt, "--origin", "47.39,8.54,488") == 0
    wpl = run_dir / "mission-agent0.waypoints"
    m = read_wpl(wpl)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(wpl)) == len(m)
    assert m.home == pytest.approx((47.39, 8.54, 488.0))
    validate_plan(json.loads((run_dir / "mission-agent0.plan").read_text()))
    gj = json.loads((run_dir / "mission-agent0.geojson").read_text())
    kinds = [f["properties"]["kind"] for f in gj["features"]]
    assert kinds[0] == "arena" and "route" in kinds and kinds.count("path") >= 2
    # a sensor footprint at every vertex of the flown route: 5 x 5 cells of 4 m, clipped
    route = next(f for f in gj["features"] if f["properties"]["kind"] == "route")
    prints = [f for f in gj["features"] if f["properties"]["kind"] == "footprint"]
    assert len(prints) == len(route["geometry"]["coordinates"])
    arena = gj["features"][0]["geometry"]["coordinates"][0]
    lons, lats = [c[0] for c in arena], [c[1] for c in arena]
    for f in prints:
        ring = f["geometry"]["coordinates"][0]
        assert ring[0] == ring[-1] and len(ring) == 5
        assert all(min(lons) - 1e-9 <= c[0] <= max(lons) + 1e-9 and
                   min(lats) - 1e-9 <= c[1] <= max(lats) + 1e-9 for c in ring)


def test_footprint_square_is_the_clipped_cell_block():
    from mission.commands import footprint_square
    from ssm.scenario import load_scenario

    sc = load_scenario(REPO / "examples" / "chapter4_case_study.toml")
    assert footprint_square(sc, 50.0, 50.0) == [(40.0, 40.0), (60.0, 40.0), (60.0, 60.0),
                                                (40.0, 60.0)]
    assert footprint_square(sc, 1.0, 99.0) == [(0.0, 88.0), (12.0, 88.0), (12.0, 100.0),
                                               (0.0, 100.0)]


def test_flown_route_cuts_each_plan_where_the_next_began():
    plans = [
        {"t": 0.0, "paths": [np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0]])]},
        {"t": 1.5, "paths": [np.array([[15.0, 0.0], [15.0, 10.0]])]},
    ]
    route = flown_route(plans, 0, speed=10.0)  # 15 m flown before the replan
    assert route.tolist() == [[0, 0], [10, 0], [15, 0], [15, 10]]


def test_export_single_replan_and_plan_file(run_dir, tmp_path):
    assert _cli("export", str(run_dir), "--format", "wpl", "--replan", "0") == 0
    assert (run_dir / "mission-agent0-replan0.waypoints").is_file()
    plan = tmp_path / "p.json"
    plan.write_text(json.dumps({"paths": [[[0, 0], [50, 0], [50, 50]]], "speed": 15.0}))
    out = tmp_path / "p.waypoints"
    assert _cli("export", str(plan), "--format", "wpl", "--end", "rtl", "--out", str(out)) == 0
    m = read_wpl(out)
    assert m.items[-1].command == 20 and m.items[2].param2 == 15.0  # RTL; DO_CHANGE_SPEED


@pytest.mark.parametrize(
    ("argv", "pattern"),
    [
        (["--agent", "3"], "--agent 3 is not allowed; allowed: 0..0"),
        (["--origin", "91,0,0"], "arena origin lat must be in [-90, 90]"),
        (["--origin", "1,2"], "--origin '1,2' is not allowed"),
        (["--replan", "999"], "--replan 999 is not allowed"),
    ],
)
def test_export_bad_input_is_one_line(run_dir, capsys, argv, pattern):
    assert _cli("export", str(run_dir), "--format", "wpl", *argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and pattern in err, err


def test_export_of_a_missing_source(tmp_path, capsys):
    assert _cli("export", str(tmp_path / "nope"), "--format", "plan") == 2
    assert "no such run folder or plan file" in capsys.readouterr().err


def test_flown_route_blends_into_a_plan_that_began_off_the_last_one():
    """A turning aircraft lags its curve: the next plan starts 2 m beside the old path.
    The route drops the old vertices within 5 x 2 m of that start instead of doubling
    back to them."""
    old = np.array([[0.0, 0.0], [4.0, 0.0], [8.0, 0.0], [12.0, 0.0], [16.0, 0.0], [20.0, 0.0]])
    plans = [{"t": 0.0, "paths": [old]},
             {"t": 1.6, "paths": [np.array([[15.0, 2.0], [19.0, 2.5], [40.0, 5.0]])]}]
    route = flown_route(plans, 0, speed=10.0)  # the schedule says 16 m by the replan
    assert route.tolist() == [[0, 0], [4, 0], [15, 2], [19, 2.5], [40, 5]]
