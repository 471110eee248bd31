import json
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from ssm.cli import main
from ssm.experiment import load_experiment
from ssm.stats import mean_ci, paired_ratio_ci
from ssm.store import ResultsStore
from ssm.sweep import run_sweep
from ssm.validation import ConfigError

ROOT = Path(__file__).resolve().parents[2]
CASE_STUDY = ROOT / "examples" / "chapter4_case_study.toml"


def write_experiment(tmp_path: Path, duration: float = 20.0, cases: int = 3, **extra) -> Path:
    text = f"""
name = "tiny"
scenario = "{CASE_STUDY}"
seed = 11
cases = {cases}
planners = ["greedy", "lawnmower"]
metrics = ["average_reward"]

[set]
"time.duration" = {duration}

[axes]
"targets.count" = [2, 5]
{extra.get("more", "")}
"""
    p = tmp_path / "exp.toml"
    p.write_text(text)
    return p


def rows_of(store_dir: Path) -> list[tuple]:
    """Result rows without the timings (which vary from run to run)."""
    store = ResultsStore.open_existing(store_dir)
    try:
        return [(r.key, r.status, r.error, json.dumps(r.metrics, sort_keys=True))
                for r in store.rows()]
    finally:
        store.close()


def test_rows_do_not_depend_on_workers_or_executor(tmp_path):
    from distributed import LocalCluster

    exp = load_experiment(write_experiment(tmp_path))
    run_sweep(exp, tmp_path / "w1", workers=1, progress=False)
    run_sweep(exp, tmp_path / "w2", workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      host="127.0.0.1", dashboard_address=None) as cluster:
        run_sweep(exp, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    one = rows_of(tmp_path / "w1")
    assert len(one) == 2 * 2 * 3
    assert all(r[1] == "completed" for r in one)
    assert one == rows_of(tmp_path / "w2") == rows_of(tmp_path / "dask")
    # planners meet the same worlds: the seed does not depend on the planner
    cases = exp.case_list()
    assert cases[0].seed_words == cases[1].seed_words and cases[0].planner != cases[1].planner


def test_a_sweep_killed_with_sigkill_resumes_without_loss_or_duplicates(tmp_path):
    exp_path = write_experiment(tmp_path, duration=100.0, cases=6)
    cmd = [sys.executable, "-m", "ssm.cli", "sweep", str(exp_path), "--workers", "1",
           "--quiet", "--out"]
    proc = subprocess.Popen([*cmd, str(tmp_path / "killed")], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    db = tmp_path / "killed" / "results.sqlite"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            if db.exists():
                try:
                    with sqlite3.connect(db) as c:
                        if c.execute("SELECT count(*) FROM results").fetchone()[0] >= 4:
                            break
                except sqlite3.OperationalError:
                    pass
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    partial = rows_of(tmp_path / "killed")
    assert 4 <= len(partial) < 24
    subprocess.run([*cmd, str(tmp_path / "killed")], check=True, timeout=300,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    subprocess.run([*cmd, str(tmp_path / "whole")], check=True, timeout=300,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    resumed = rows_of(tmp_path / "killed")
    assert len(resumed) == len({r[0] for r in resumed}) == 24
    assert set(partial) <= set(resumed)
    assert resumed == rows_of(tmp_path / "whole")


def test_rerunning_a_finished_sweep_runs_nothing(tmp_path):
    exp = load_experiment(write_experiment(tmp_path, cases=1))
    first = run_sweep(exp, tmp_path / "r", workers=1, progress=False)
    again = run_sweep(exp, tmp_path / "r", workers=1, progress=False)
    assert (first.ran, again.ran, again.already_done) == (4, 0, 4)
    more = run_sweep(exp, tmp_path / "r", cases=2, workers=1, progress=False)
    assert (more.ran, more.already_done, more.total) == (4, 4, 8)


def test_mean_ci_against_scipy():
    rng = np.random.default_rng(0)
    for n in (2, 5, 30, 100):
        x = rng.normal(3.0, 2.0, size=n)
        est = mean_ci(x)
        low, high = stats.t.interval(0.95, n - 1, loc=x.mean(), scale=stats.sem(x))
        assert est.mean == pytest.approx(x.mean(), abs=1e-12)
        assert (est.low, est.high) == pytest.approx((low, high), abs=1e-12)
    one = mean_ci([4.0])
    assert one.mean == 4.0 and np.isnan(one.low)
    assert mean_ci([]).n == 0


def fieller_by_t_tests(a, b):
    """The 95 % ratio interval found independently: the two theta at which scipy's paired
    t-test of a - theta b has p = 0.05, by root finding either side of the ratio."""
    from scipy.optimize import brentq

    def p_minus(theta):
        return stats.ttest_1samp(a - theta * b, 0.0).pvalue - 0.05

    r = a.mean() / b.mean()
    return brentq(p_minus, r - 1e3, r, xtol=1e-12), brentq(p_minus, r, r + 1e3, xtol=1e-12)


def test_paired_ratio_ci_is_the_set_a_paired_t_test_does_not_reject():
    rng = np.random.default_rng(3)
    for n, rho in ((3, 0.0), (8, 0.6), (30, 0.9), (30, -0.5)):
        b = rng.normal(10.0, 2.0, n)
        a = 0.6 * b * rho + rng.normal(4.0, 1.5, n)
        est = paired_ratio_ci(a, b)
        assert est.n == n and est.mean == pytest.approx(a.mean() / b.mean(), rel=1e-12)
        if stats.ttest_1samp(b, 0.0).pvalue >= 0.05:  # far theta never rejected: unbounded
            assert n == 3 and np.isnan(est.low) and np.isnan(est.high)
        else:
            assert (est.low, est.high) == pytest.approx(fieller_by_t_tests(a, b), rel=1e-7)
    # large n, small noise: close to the delta method's interval
    b = rng.normal(50.0, 1.0, 400)
    a = 0.8 * b + rng.normal(0.0, 0.5, 400)
    r = a.mean() / b.mean()
    half = 1.96 * np.std(a - r * b, ddof=1) / np.sqrt(400) / b.mean()
    est = paired_ratio_ci(a, b)
    assert (est.low, est.high) == pytest.approx((r - half, r + half), rel=1e-3)


def test_paired_ratio_ci_a_denominator_indistinguishable_from_zero_has_no_bounds():
    rng = np.random.default_rng(5)
    b = rng.normal(0.0, 3.0, 10)
    est = paired_ratio_ci(rng.normal(2.0, 1.0, 10), b - b.mean() + 0.1)
    assert np.isfinite(est.mean) and np.isnan(est.low) and np.isnan(est.high)
    assert np.isnan(paired_ratio_ci([1.0], [2.0]).low)
    assert np.isnan(paired_ratio_ci([], []).mean)
    with pytest.raises(ValueError, match="paired samples differ in length: 2 and 1"):
        paired_ratio_ci([1.0, 2.0], [1.0])


def test_report_says_unbounded_when_the_other_mean_may_be_zero_and_keeps_the_sign():
    from ssm.report import render_report
    from ssm.store import ResultRow

    exp = {"title": "t", "name": "n", "source": "s", "seed": 1, "cases": 6,
           "planners": ["a", "b"], "metrics": ["average_reward"], "figures": [], "tables": [],
           "axes": [{"name": "targets.count", "labels": [3]}]}

    def line(a, b):
        rows = [ResultRow(f"{p}{i}", {"targets.count": 3}, p, i, "completed", None,
                          {"average_reward": float(v)}, {})
                for p, vals in (("a", a), ("b", b)) for i, v in enumerate(vals)]
        text = render_report(exp, rows).split("a − b, paired")[1]
        return next(ln for ln in text.splitlines() if ln.startswith("| 3 |")).split("|")[-2]

    assert line([1, 2, 3, 2, 1, 2], [-1, 1, 0.5, -0.5, 1, -0.8]).strip().endswith("[unbounded]")
    # b's mean negative: a − b > 0 reads as a positive change of |mean b|
    a, b = np.array([-1.0, -1.1, -0.9, -1.2]), np.array([-2.0, -2.1, -1.8, -2.3])
    r_low, r_high = fieller_by_t_tests(a, b)
    assert line(a, b).strip() == (f"{100 * (1 - a.mean() / b.mean()):+.1f} % "
                                  f"[{100 * (1 - r_high):+.1f}, {100 * (1 - r_low):+.1f}] %")


def test_report_and_plot_aggregate_the_store(tmp_path, capsys):
    exp = load_experiment(write_experiment(tmp_path, cases=3))
    run_sweep(exp, tmp_path / "r", workers=1, progress=False)
    assert main(["report", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    store = ResultsStore.open_existing(tmp_path / "r")
    rows = store.rows()
    store.close()
    vals = [r.metrics["average_reward"] for r in rows
            if r.planner == "greedy" and r.cell["targets.count"] == 5]
    est = mean_ci(vals)
    line = next(ln for ln in out.splitlines() if ln.startswith("| 5 | greedy | 3 |"))
    assert f"{est.mean:.4g}" in line and f"{est.low:.4g}" in line
    assert "mean planning CPU time per plan" in out
    assert "mean planning CPU time per plan, in reference plans" in out  # D76
    assert (tmp_path / "r" / "report.md").read_text() in out
    assert main(["plot", str(tmp_path / "r")]) == 0
    png = tmp_path / "r" / "tiny.png"
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["plot", str(tmp_path / "r"), "--figure", "nope"]) == 2
    assert "--figure 'nope' is not a figure" in capsys.readouterr().err
    named = tmp_path / "named"  # a store file of its own name, as in docs/results
    named.mkdir()
    (tmp_path / "r" / "results.sqlite").rename(named / "tiny.sqlite")
    assert main(["report", str(named / "tiny.sqlite")]) == 0
    assert (named / "tiny.md").read_text() in capsys.readouterr().out


def test_plot_leaves_out_the_panels_of_cells_the_constraints_exclude(tmp_path, monkeypatch):
    from ssm import plots
    from ssm.store import ResultRow

    # the thesis's n >= m: of the four (m, n) panels, (3, 2) was never run
    exp = {"title": "t", "name": "n", "source": "s", "seed": 1, "cases": 2,
           "planners": ["cooperative"], "metrics": ["average_uncertainty"],
           "axes": [{"name": "agents.count", "labels": [2, 3]},
                    {"name": "targets.count", "labels": [2, 3]},
                    {"name": "targets.speed", "labels": [1.0, 2.0]}],
           "figures": [], "tables": []}
    rows = [ResultRow(f"{m}{n}{v}{i}", {"agents.count": m, "targets.count": n,
                                        "targets.speed": v}, "cooperative", i, "completed",
                      None, {"average_uncertainty": 10.0 * m + n + i}, {})
            for m, n in ((2, 2), (2, 3), (3, 3)) for v in (1.0, 2.0) for i in range(2)]
    spec = {"name": "f", "metric": "average_uncertainty", "x": "targets.speed",
            "series": "planner", "panels": ["agents.count", "targets.count"], "kind": "line",
            "title": ""}
    kept = []
    monkeypatch.setattr(plots.plt, "close", kept.append)

    def places():  # (row, column) of each panel: a table of m by n
        (fig,) = kept[-1:]
        return sorted((ax.get_subplotspec().rowspan.start, ax.get_subplotspec().colspan.start)
                      for ax in fig.axes if ax.get_title())

    plots.draw_figure(exp, rows, spec, tmp_path / "three.png")
    assert places() == [(0, 0), (0, 1), (1, 1)]  # m = 3, n = 2 left blank, not drawn empty
    rows += [ResultRow(f"32{v}", {"agents.count": 3, "targets.count": 2, "targets.speed": v},
                       "cooperative", 0, "completed", None, {"average_uncertainty": 1.0}, {})
             for v in (1.0, 2.0)]
    plots.draw_figure(exp, rows, spec, tmp_path / "four.png")
    assert places() == [(0, 0), (0, 1), (1, 0), (1, 1)]


def test_report_pairs_the_first_planner_with_each_other_on_the_same_cases():
    from ssm.report import render_report
    from ssm.store import ResultRow

    exp = {"title": "t", "name": "n", "source": "s", "seed": 1, "cases": 6,
           "planners": ["cooperative", "noncooperative", "greedy"],
           "metrics": ["average_reward"], "figures": [], "tables": [],
           "axes": [{"name": "targets.count", "labels": [3, 5]}]}
    rng = np.random.default_rng(4)
    coop, non = rng.normal(3.0, 0.5, 6), rng.normal(2.6, 0.5, 6)
    rows = []
    for i in range(6):
        rows.append(ResultRow(f"c{i}", {"targets.count": 3}, "cooperative", i, "completed",
                              None, {"average_reward": float(coop[i])}, {}))
        status = "error" if i == 4 else "completed"  # case 4 has no pair, case 5 neither
        if i != 5:
            rows.append(ResultRow(f"n{i}", {"targets.count": 3}, "noncooperative", i, status,
                                  None, {"average_reward": float(non[i])}, {}))
    text = render_report(exp, rows)
    assert "## average_reward: cooperative − noncooperative, paired on the same cases" in text
    assert "## average_reward: cooperative − greedy, paired on the same cases" in text
    d = coop[:4] - non[:4]
    low, high = stats.t.interval(0.95, 3, loc=d.mean(), scale=stats.sem(d))
    section = text.split("cooperative − noncooperative, paired")[1].split("##")[0]
    line = next(ln for ln in section.splitlines() if ln.startswith("| 3 |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1] == "4" and float(cells[2]) == pytest.approx(d.mean(), rel=1e-3)
    lo, hi = (float(v) for v in cells[3].strip("[]").split(","))
    assert (lo, hi) == pytest.approx((low, high), rel=1e-3)
    assert cells[4] == f"{int((d > 0).sum())} of 4"
    r_low, r_high = fieller_by_t_tests(coop[:4], non[:4])
    assert cells[5] == (f"{100 * (coop[:4].mean() / non[:4].mean() - 1):+.1f} % "
                        f"[{100 * (r_low - 1):+.1f}, {100 * (r_high - 1):+.1f}] %")
    assert "| 5 |" not in section  # no pairs in that cell: no line
    greedy = text.split("cooperative − greedy, paired")[1].split("##")[0]
    assert "| 3 |" not in greedy  # greedy flew no case
    one = render_report({**exp, "planners": ["cooperative"]}, rows[:1])
    assert "paired on the same cases" not in one


def test_a_table_of_one_planner_and_resuming_takes_the_files_new_tables(tmp_path, capsys):
    table = """
[[tables]]
name = "time"
title = "greedy only"
rows = "targets.count"
columns = "targets.count"
metric = "average_reward"
planner = "greedy"
"""
    p = write_experiment(tmp_path, cases=2)
    run_sweep(load_experiment(p), tmp_path / "r", workers=1, progress=False)
    p.write_text(p.read_text() + table)  # presentation only: the same experiment
    assert main(["sweep", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["report", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    section = out.split("## greedy only")[1]
    assert "`average_reward` per case, greedy only" in section
    store = ResultsStore.open_existing(tmp_path / "r")
    rows = store.rows()
    store.close()
    greedy = np.mean([r.metrics["average_reward"] for r in rows
                      if r.planner == "greedy" and r.cell["targets.count"] == 5])
    pooled = np.mean([r.metrics["average_reward"] for r in rows
                      if r.cell["targets.count"] == 5])
    line = next(ln for ln in section.splitlines() if ln.startswith("| 5 |"))
    assert float(line.split("|")[3]) == pytest.approx(greedy, rel=5e-3)  # 3 digits
    assert greedy != pytest.approx(pooled, rel=5e-3)  # the filter made the difference
    p.write_text(p.read_text().replace('planner = "greedy"', 'planner = "fsoa"'))
    assert main(["sweep", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "tables[0].planner = 'fsoa' is not one of the planners" in err
    assert err.count("\n") == 1


def test_report_pairs_each_level_of_a_paired_axis_with_its_first():
    from ssm.report import render_report
    from ssm.store import ResultRow

    levels = ["1x (600)", "10x (6000)"]
    exp = {"title": "t", "name": "n", "source": "s", "seed": 1, "cases": 8,
           "planners": ["cooperative"], "metrics": ["average_reward"], "figures": [],
           "tables": [], "paired_axes": ["planner.iterations"],
           "axes": [{"name": "agents.count", "labels": [3, 5]},
                    {"name": "planner.iterations", "labels": levels}]}
    rng = np.random.default_rng(7)
    one, ten = rng.normal(3.8, 0.3, 8), rng.normal(4.0, 0.3, 8)
    rows = [ResultRow(f"{lv}{i}", {"agents.count": 5, "planner.iterations": lv},
                      "cooperative", i, "completed", None, {"average_reward": float(v[i])}, {})
            for lv, v in zip(levels, (one, ten)) for i in range(8)]
    text = render_report(exp, rows)
    title = "## average_reward: planner.iterations 10x (6000) − 1x (600), paired on the same cases"
    section = text.split(title)[1].split("##")[0]
    line = next(ln for ln in section.splitlines() if ln.startswith("| 5 | cooperative |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    d = ten - one
    low, high = stats.t.interval(0.95, 7, loc=d.mean(), scale=stats.sem(d))
    assert cells[2] == "8" and float(cells[3]) == pytest.approx(d.mean(), rel=1e-3)
    lo, hi = (float(v) for v in cells[4].strip("[]").split(","))
    assert (lo, hi) == pytest.approx((low, high), rel=1e-3)
    r_low, r_high = fieller_by_t_tests(ten, one)
    assert cells[6] == (f"{100 * d.mean() / one.mean():+.1f} % "
                        f"[{100 * (r_low - 1):+.1f}, {100 * (r_high - 1):+.1f}] %")
    assert "| 3 |" not in section  # no case flew with 3 agents
    assert "paired on the same cases" not in render_report({**exp, "paired_axes": []}, rows)


BAD = [
    ('planners = ["greedy", "greedy"]', "planners = ['greedy', 'greedy'] is not allowed"),
    ('planners = ["dynamic"]', "plans for evasive targets, not for targets.kind = 'random'"),
    ('cases = 0', "cases = 0 is out of range"),
    ('metrics = ["speed"]', "metrics = 'speed' is not a known metric"),
    ('colour = "red"', "unknown key 'colour'"),
    ('scenario = "nope.toml"', "no such file"),
]


@pytest.mark.parametrize(("line", "message"), BAD, ids=[b[1][:30] for b in BAD])
def test_bad_experiment_files_give_one_line(tmp_path, capsys, line, message):
    p = write_experiment(tmp_path)
    text = p.read_text()
    key = line.split("=")[0].strip()
    lines = [ln for ln in text.splitlines() if not ln.startswith(f"{key} =")]
    lines.insert(1, line)
    p.write_text("\n".join(lines))
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_a_bad_axis_value_names_its_cell(tmp_path, capsys):
    p = write_experiment(tmp_path, more='"targets.p_stay" = [0.5, 1.5]')
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "targets.p_stay = 1.5 is out of range" in err and "in cell" in err


def test_a_mismatched_or_corrupt_store_is_refused(tmp_path, capsys):
    exp = load_experiment(write_experiment(tmp_path, cases=1))
    run_sweep(exp, tmp_path / "r", workers=1, progress=False)
    other = write_experiment(tmp_path, duration=30.0, cases=1)
    assert main(["sweep", str(other), "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "holds results of a different experiment" in err
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "results.sqlite").write_bytes(b"this is not sqlite" * 100)
    assert main(["sweep", str(other), "--out", str(tmp_path / "bad"), "--quiet"]) == 2
    assert "is not a results store" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "nowhere")]) == 2
    assert "no results store" in capsys.readouterr().err


def test_paired_axes_share_the_case_seeds_and_other_axes_do_not(tmp_path):
    base = write_experiment(tmp_path, cases=2)
    unpaired = load_experiment(base)
    text = base.read_text().replace('metrics = ["average_reward"]',
                                    'metrics = ["average_reward"]\npaired_axes = ["targets.count"]')
    p = tmp_path / "paired.toml"
    p.write_text(text)
    paired = load_experiment(p)
    seeds = {}
    for c in paired.case_list():
        seeds.setdefault(c.index, set()).add(c.seed_words)
    assert all(len(s) == 1 for s in seeds.values())  # n = 2 and n = 5 meet the same seeds
    other = {}
    for c in unpaired.case_list():
        other.setdefault(c.index, set()).add(c.seed_words)
    assert all(len(s) == 2 for s in other.values())
    assert paired.identity() != unpaired.identity()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('paired_axes = ["targets.count"]', 'paired_axes = ["nope"]'))
    with pytest.raises(ConfigError, match="paired_axes names 'nope', which is not an axis"):
        load_experiment(bad)


def test_constraints_compare_axis_values_and_settings_may_not_shadow_an_axis(tmp_path):
    text = write_experiment(tmp_path).read_text()
    p = tmp_path / "c.toml"
    p.write_text(text.replace('metrics = ["average_reward"]',
                              'metrics = ["average_reward"]\nconstraints = ["agents.comm_range >= 40"]')
                 .replace('[axes]', '[axes]\n"agents.comm_range" = [inf, 50.0, 30.0]'))
    exp = load_experiment(p)
    assert sorted({c["agents.comm_range"] for c in exp.cells}, key=str) == [50.0, "inf"]
    p.write_text(text.replace('[axes]', '[planner_settings.greedy]\nhorizon = 5.0\n\n[axes]\n'
                                        '"planner.horizon" = [5.0, 10.0]'))
    with pytest.raises(ConfigError, match=r"would override the axis that sets planner\.horizon"):
        load_experiment(p)


def test_a_bar_figure_draws_no_bar_for_a_cell_without_cases(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from ssm import plots
    from ssm.store import ResultRow

    exp = {"title": "t", "name": "n", "axes": [{"name": "agents.count", "labels": [2, 5]},
                                               {"name": "targets.count", "labels": [2, 7]}],
           "planners": ["cooperative", "noncooperative"]}
    rows = [ResultRow(f"{p}{m}{n}{i}", {"agents.count": m, "targets.count": n}, p, i,
                      "completed", None, {"average_reward": 1.0 + i}, {})
            for p in exp["planners"] for m, n in [(2, 2), (2, 7), (5, 7)] for i in range(3)]
    kept = []
    monkeypatch.setattr(plots.plt, "close", kept.append)
    spec = {"x": "targets.count", "series": "planner", "panels": ["agents.count"],
            "kind": "bar", "metric": "average_reward", "title": ""}
    plots.draw_figure(exp, rows, spec, tmp_path / "f.png")
    (fig,) = kept
    levels = [ax for ax in fig.axes if ax.patches]  # (the paired-difference panels have none)
    assert [len(ax.patches) for ax in levels] == [4, 2]  # m = 5 flew no n = 2: no bar, not 0
    # ... and no empty slot for it either
    assert [len(ax.get_xticks()) for ax in levels] == [2, 1]
    heights = {round(p.get_height(), 6) for ax in fig.axes for p in ax.patches}
    assert heights == {2.0}  # the mean of 1, 2, 3
    plt.close(fig)
