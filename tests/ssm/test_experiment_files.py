"""Every experiment file of examples/experiments/ expresses its thesis figure: it loads, or
fails only because a planner is not built yet (issue 3, item 6)."""

import re
from pathlib import Path

import pytest

from ssm.experiment import experiment_from_dict, load_experiment
from ssm.validation import ConfigError, load_toml

EXPERIMENTS = sorted((Path(__file__).parents[2] / "examples" / "experiments").glob("*.toml"))

# Every comparative figure and table of chapters 4-6 has a file naming it.
THESIS_ITEMS = (
    ["4_18", "4_21", "4_22", "4_23", "5_8", "5_9", "5_10", "5_11", "6_5", "6_6"]
    + [f"6_{k}" for k in range(12, 41)]
)
THESIS_TABLES = ["4_1", "5_1"] + [f"6_{k}" for k in range(1, 7)]


def _figures_covered() -> set[str]:
    covered = set()
    for p in EXPERIMENTS:
        m = re.fullmatch(r"fig(\d)_(\d+)(?:-\d_(\d+))?", p.stem)
        if m:
            ch, lo, hi = m.group(1), int(m.group(2)), int(m.group(3) or m.group(2))
            covered |= {f"{ch}_{k}" for k in range(lo, hi + 1)}
    return covered


def test_every_thesis_figure_and_table_has_a_file():
    covered = _figures_covered()
    assert [f for f in THESIS_ITEMS if f not in covered] == []
    names = {p.stem for p in EXPERIMENTS}
    tables = {t["name"]: (p.stem, t) for p in EXPERIMENTS
              for t in load_toml(p).get("tables", [])}
    assert [t for t in THESIS_TABLES if f"table{t}" not in names | set(tables)] == []
    # chapter 6's tables come from their figure's sweep, laid out as in the thesis
    for t in THESIS_TABLES[2:]:
        stem, spec = tables[f"table{t}"]
        assert stem.startswith("fig6_"), stem
        assert (spec["rows"], spec["columns"], spec["planner"]) == (
            "agents.count", "targets.count", "cooperative")


@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: p.stem)
def test_file_loads_or_waits_only_for_a_missing_part(path):
    try:
        exp = load_experiment(path)
    except ConfigError as exc:
        assert "not available yet" in str(exc), str(exc)
        # The rest of the file must be valid: with a planner that exists, only a missing
        # target model may still be refused.
        raw = load_toml(path)
        raw["planners"], raw["planner_settings"] = ["greedy"], {}
        for f in raw.get("figures", []):
            f.pop("series", None)
        try:
            exp = experiment_from_dict(raw, path)
        except ConfigError as inner:
            # evasive targets are built now (issue 5), but greedy does not plan for them: the
            # multi-agent evasive files of chapter 6 wait for the cooperative planners
            assert "targets.kind = 'evasive'" in str(inner), str(inner)
            assert "allowed with evasive targets" in str(inner), str(inner)
            return
    if re.fullmatch(r"(fig\d_\d+(-\d_\d+)?|table\d_\d)", path.stem):
        assert exp.cases == 100  # the thesis's studies: 100 cases of 200 s
    assert exp.cells
    assert exp.figures or exp.tables


def test_thesis_parameters_of_fig4_18():
    exp = load_experiment(EXPERIMENTS[0].parent / "fig4_18.toml")
    assert exp.planners == ("reactive", "hybrid", "fsoa")
    axes = {a.name: a.labels for a in exp.axes}
    assert axes == {
        "sensor.model": ("perfect", "imperfect"),
        "targets.p_stay": (0.6, 0.7, 0.8),
        "targets.count": (2, 3, 5, 7),
    }
    assert len(exp.cells) == 24
    base = exp.base
    assert base["arena"]["length"] == 100.0 and base["arena"]["cell_size"] == 4.0
    assert base["sensor"]["footprint"] == 5 and base["time"]["duration"] == 200.0


def test_cooperative_files_sweep_only_n_at_least_m():
    raw = load_toml(EXPERIMENTS[0].parent / "fig6_5.toml")
    raw["planners"] = ["greedy"]
    raw.pop("planner_settings")  # the cooperative planners' settings: greedy has none
    raw.pop("tables")  # (one is of the cooperative planner only)
    exp = experiment_from_dict(raw, EXPERIMENTS[0].parent / "fig6_5.toml")
    cells = exp.cells
    assert all(c["targets.count"] >= c["agents.count"] for c in cells)
    # m = 2: 4 values of n, m = 3: 3, m = 5: 2; times 3 values of p_s
    assert len(cells) == (4 + 3 + 2) * 3
