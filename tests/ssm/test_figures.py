"""Issue 47: one figure style (labels and units, fixed colour scales, one colour per agent,
numeric sweep axes, paired-difference panels) and the replay of a run (ssm animate)."""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ssm.cli import main
from ssm.experiment import METRICS, TIMINGS
from ssm.figure_style import (
    AGENT_COLOURS,
    P_UNKNOWN_RANGE,
    QUANTITIES,
    TARGET_COLOURS,
    agent_colour,
    axis_scale,
)
from ssm.replay import MAP_PERIOD_S, load_replay
from ssm.runner import run_mission
from ssm.scenario import load_scenario
from ssm.store import ResultRow

ROOT = Path(__file__).resolve().parents[2]
CH4 = ROOT / "examples" / "chapter4_case_study.toml"
CH5 = ROOT / "examples" / "chapter5_case_study.toml"
CH6 = ROOT / "examples" / "chapter6_random_case_study.toml"


@pytest.fixture(scope="module")
def ch4_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ch4")
    s = load_scenario(CH4, {"time.duration": 30.0, "planner.name": "reactive"})
    return s, run_mission(s, out_dir=out), out


def test_every_metric_and_every_shipped_axis_has_a_label():
    names = set(METRICS) | set(TIMINGS)
    for path in (ROOT / "examples" / "experiments").glob("*.toml"):
        doc = tomllib.loads(path.read_text())
        for key, value in doc.get("axes", {}).items():
            names |= ({f"{key}.{k}" for k in value} if isinstance(value, dict) else {key})
    missing = sorted(n for n in names if n not in QUANTITIES)
    assert not missing, f"no label or unit for {missing}"
    assert QUANTITIES["turn_radius"].axis_label() == r"turning radius $r_c$ (m)"
    assert QUANTITIES["targets.speed"].unit == "m/s"


def test_numeric_sweep_axes_are_drawn_to_scale():
    assert axis_scale([0, 5, 10, 20, 40, 80]) == ("symlog", {"linthresh": 5.0, "linscale": 0.5})
    assert axis_scale([1, 10, 100]) == ("log", {})
    assert axis_scale([2, 3, 5, 7]) == ("linear", {})
    assert axis_scale([1.0, 1.5, 4.5]) == ("linear", {})
    assert axis_scale(["agile", "vehicle"]) == ("category", {})
    assert axis_scale([True, False]) == ("category", {})


def test_agents_and_targets_never_share_a_colour():
    assert not set(AGENT_COLOURS) & set(TARGET_COLOURS)
    assert agent_colour(0) == agent_colour(len(AGENT_COLOURS))


def test_the_replay_holds_pu_as_the_mission_had_it(ch4_run):
    s, res, out = ch4_run
    replay = load_replay(out)
    stride = round(MAP_PERIOD_S / s.time.dt)
    assert np.allclose(np.diff(replay.map_times), stride * s.time.dt)
    # each unknown target's map sums to one, so P_u (eq. 3.7) sums to how many are unknown
    steps = [replay.step_at(t) for t in replay.map_times]
    unknown = s.targets.count - res.known[steps].sum(axis=1)
    assert np.allclose(replay.maps.astype(float).sum(axis=1), unknown, atol=5e-3)
    # the trace read back is the mission's own
    assert np.allclose(replay.poses[:, :, :2], res.poses[:, :, :2], atol=1e-3)
    frame = replay.frame(12.3)
    assert frame.time == pytest.approx(12.2)
    assert np.allclose(frame.poses, replay.poses[61])
    plan_t = max(e["t"] for e in res.events if e["event"] == "replan" and e["t"] <= 12.2)
    plan = next(e for e in res.events if e["event"] == "replan" and e["t"] == plan_t)
    assert np.allclose(frame.plans[0], plan["paths"][0])


def test_the_arena_colours_pu_on_one_fixed_scale_and_each_agent_in_its_own_colour(tmp_path):
    import matplotlib.pyplot as plt

    from ssm.figures import ArenaView

    s = load_scenario(CH6, {"time.duration": 5.0, "planner.iterations": 50,
                            "planner.independent_iterations": 20})
    run_mission(s, out_dir=tmp_path)
    replay = load_replay(tmp_path)
    fig, ax = plt.subplots()
    view = ArenaView(ax, replay)
    view.update(replay.frame(replay.duration))
    assert (view.map_image.norm.vmin, view.map_image.norm.vmax) == P_UNKNOWN_RANGE
    assert [u.get_color() for u in view.uavs] == [agent_colour(a) for a in range(3)]
    assert [t.get_color() for t in view.tracks] == [agent_colour(a) for a in range(3)]
    # the axes hold everything flown, also outside the arena
    x0, x1 = ax.get_xlim()
    assert x0 <= replay.poses[:, :, 0].min() and x1 >= replay.poses[:, :, 0].max()
    labels = [h.get_label() for h in view.legend_handles()]
    assert "plan ahead (next 4 waypoints)" in labels and "target, known" in labels
    assert labels[:3] == ["UAV 0", "UAV 1", "UAV 2"]
    plt.close(fig)


def test_ssm_animate_writes_a_gif_of_the_run(ch4_run, tmp_path, capsys):
    from PIL import Image

    _, _, run = ch4_run
    out = tmp_path / "r.gif"
    assert main(["animate", str(run), "--out", str(out), "--fps", "5", "--speed", "10",
                 "--quiet"]) == 0
    with Image.open(out) as im:
        assert im.n_frames == 16  # 30 s at 10x and 5 frames/s: t = 0, 2, ..., 30
        assert im.info["duration"] == 200
        im.seek(15)
        assert im.size == (750, 840)  # 5 x 5.6 in at the default 150 dpi


def test_ssm_animate_writes_an_mp4(ch4_run, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    _, _, run = ch4_run
    out = tmp_path / "r.mp4"
    assert main(["animate", str(run), "--out", str(out), "--speed", "30", "--quiet"]) == 0
    assert out.read_bytes()[4:8] == b"ftyp"


@pytest.mark.parametrize("args, says", [
    (["--out", "x.avi"], "allowed: a file name ending in .gif or .mp4"),
    (["--speed", "0"], "--speed = 0 is not allowed; allowed: 0.1 to 1000"),
    (["--fps", "500"], "--fps = 500 is not allowed; allowed: 1 to 60"),
])
def test_bad_animation_options_get_one_line_and_write_nothing(ch4_run, tmp_path, capsys,
                                                              args, says):
    _, _, run = ch4_run
    argv = ["animate", str(run), *args]
    if "--out" in args:
        argv[argv.index("x.avi")] = str(tmp_path / "x.avi")
    before = sorted(p.name for p in run.iterdir())
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert says in err and "\n" not in err
    assert sorted(p.name for p in run.iterdir()) == before
    assert not list(tmp_path.iterdir())


def test_a_replay_that_stops_half_way_leaves_no_file(ch4_run, tmp_path):
    from ssm.animation import animate

    _, _, run = ch4_run

    def stop(i, n):
        if i == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        animate(load_replay(run), tmp_path / "r.gif", speed=30, on_frame=stop)
    assert not list(tmp_path.iterdir())


def test_ssm_run_animate_and_a_chapter5_replay(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(CH5), "--duration", "10", "--set", "planner.iterations=300",
                 "--out", str(out), "--animate", "--quiet", "--no-figures"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert "replay.gif" in capsys.readouterr().out and "replay.gif" in summary["outputs"]
    assert (out / "replay.gif").stat().st_size > 10_000
    replay = load_replay(out)
    # each evader's occupancy map holds as many cells as its uncertainty E says (def. 3.2)
    steps = [replay.step_at(t) for t in replay.map_times]
    assert (replay.maps.sum(axis=2) == replay.per_target[steps]).all()
    assert summary["turn_radius_m"] == 0.0


def _rows(values_a, values_b, cell):
    return ([ResultRow(f"a{i}", cell, "a", i, "completed", None, {"m": v}, {})
             for i, v in values_a.items()] +
            [ResultRow(f"b{i}", cell, "b", i, "completed", None, {"m": v}, {})
             for i, v in values_b.items()])


def test_the_paired_difference_is_taken_on_the_cases_both_completed():
    from scipy import stats

    from ssm.plots import paired_differences

    a = {0: 1.0, 1: 2.0, 2: 4.0, 3: 9.0}
    b = {0: 0.5, 1: 1.0, 2: 3.0, 5: -1.0}  # case 3 only in a, case 5 only in b
    est = paired_differences(_rows(a, b, {"x": 1}), "m", "planner", "a", "b")
    d = np.array([0.5, 1.0, 1.0])
    assert est.n == 3 and est.mean == pytest.approx(d.mean())
    half = stats.t.ppf(0.975, 2) * d.std(ddof=1) / np.sqrt(3)
    assert est.half_width == pytest.approx(half)


def test_a_sweep_figure_has_difference_panels_a_numeric_axis_and_says_what_its_bars_are(
        tmp_path, monkeypatch):
    from ssm import plots

    exp = {"title": "Turning radius", "name": "n", "planners": ["a", "b"],
           "axes": [{"name": "turn_radius", "labels": [0, 5, 80]}], "metrics": ["m"]}
    rng = np.random.default_rng(0)
    rows = []
    for r in (0, 5, 80):
        rows += _rows({i: rng.normal() for i in range(5)}, {i: rng.normal() for i in range(5)},
                      {"turn_radius": r})
    kept = []
    monkeypatch.setattr(plots.plt, "close", kept.append)
    spec = {"x": "turn_radius", "series": "planner", "panels": [], "kind": "line",
            "metric": "m", "title": ""}
    plots.draw_figure(exp, rows, spec, tmp_path / "f.png")
    (fig,) = kept
    level, diff = fig.axes
    assert level.get_xscale() == "symlog" and list(level.get_xticks()) == [0, 5, 80]
    assert "turning radius $r_c$ (m)" in diff.get_xlabel()
    text = " ".join(t.get_text() for t in fig.texts)
    assert "mean of 5 cases each" in text and "Student-t 95 %" in text and "paired" in text
    # the difference drawn at r = 5 is b - a on the same cases
    cell = [r for r in rows if r.cell["turn_radius"] == 5]
    want = plots.paired_differences(cell, "m", "planner", "b", "a").mean
    drawn = [line.get_ydata()[0] for line in diff.lines if len(line.get_xdata()) == 1
             and line.get_xdata()[0] == 5 and line.get_marker() not in ("None", "", "_")]
    assert drawn and drawn[0] == pytest.approx(want)
    fig.clf()


def test_a_script_draws_figures_only_when_it_asks(tmp_path):
    import ssm

    quiet = ssm.run(CH4, overrides={"time.duration": 5.0}, seed=1, out=tmp_path / "a")
    assert not list((tmp_path / "a").glob("*.png"))
    assert "replay.npz" in quiet.summary["outputs"]  # it can still be replayed
    drawn = ssm.run(CH4, overrides={"time.duration": 5.0}, seed=1, out=tmp_path / "b",
                    figures=True)
    assert {"arena.png", "belief.png"} <= set(drawn.summary["outputs"])
    assert drawn.summary["average_reward"] == quiet.summary["average_reward"]


def test_the_plan_is_drawn_ahead_of_the_uav_in_the_order_it_is_flown():
    from ssm.figures import plan_ahead

    # an out-and-back plan: the UAV at (5, 0.1) is on the first leg, which the return leg
    # passes too; what is ahead is the rest of the first leg, then the turn and the way back
    plan = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 0.2], [-5.0, 0.0]])
    ahead = plan_ahead(plan, 5.0, 0.1, 3, tolerance=1.0)
    assert np.allclose(ahead, [[5.0, 0.1], [10.0, 0.0], [10.0, 5.0], [0.0, 0.2]])
    # past the turn, on the way back, only the return is ahead
    back = plan_ahead(plan, 4.0, 2.4, 3, tolerance=1.0)
    assert np.allclose(back, [[4.0, 2.4], [0.0, 0.2], [-5.0, 0.0]])
