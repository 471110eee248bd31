"""docs/claims.md, the thesis's claims C1-C12 (issue 49's must-show): the table is whole and
its headline numbers are what the committed stores give today (recomputed here with
examples/studies/claims_numbers.py's own functions, so the page cannot drift from them)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

import ssm

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "claims.md"
STATUSES = ("reproduced", "partly", "not reproduced", "not yet tested")


def _study():
    path = ROOT / "examples" / "studies" / "claims_numbers.py"
    spec = importlib.util.spec_from_file_location("claims_numbers", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def page() -> str:
    return PAGE.read_text().replace("\u2212", "-")  # the page's minus signs as ASCII


def _rows(page: str) -> dict[str, str]:
    return {m.group(1): m.group(2) for m in re.finditer(r"^\| (C\d+) \|(.*)\|$", page, re.M)}


def test_the_table_has_every_claim_once_with_a_status_and_the_totals_add_up(page):
    rows = _rows(page)
    assert list(rows) == [f"C{i}" for i in range(1, 13)]
    status = {}
    for cid, row in rows.items():
        found = re.findall(r"\*\*(" + "|".join(STATUSES) + r")\*\*", row.split("|")[-1])
        assert len(found) == 1, (cid, row[-120:])
        status[cid] = found[0]
    totals = re.search(r"^Totals: (.*)$", page, re.M).group(1)
    for s in STATUSES:
        ids = [c for c, v in status.items() if v == s]
        if ids:
            assert re.search(rf"{len(ids)} {s} \(", totals), (s, ids, totals)
    # every claim has its own section with the evidence and how to reproduce it
    for cid in rows:
        assert re.search(rf"^### {cid}: ", page, re.M), cid


def test_the_headline_numbers_are_the_stores(page):
    st = _study()
    results = ROOT / "docs" / "results"
    d = ssm.load_results(results / "fig4_18.sqlite")
    j = st.paired(d, "reactive", "fsoa", "average_reward", st.C4)
    pooled = st.fmt(j["diff"]).split(" (n")[0]
    assert pooled == "+0.051 [+0.038, +0.063]"
    assert f"reactive - FSOA {pooled}" in page
    up, _down, _ge, n = st.cells_summary(j, st.C4)
    assert (up, n) == (9, 24) and "9, 6 and 9 of 24" in page
    g = ssm.load_results(results / "fig4_22.sqlite")
    j = st.paired(g, "reactive", "fsoa", "average_reward", ["targets.p_stay", "targets.count"])
    assert f"reactive - FSOA {st.fmt(j['diff']).split(' (n')[0]}" in page
    e = ssm.load_results(results / "fig5_8.sqlite")
    j = st.paired(e, "dynamic", "fixed_pattern", "average_uncertainty",
                  ["targets.speed", "targets.count"])
    below = sum(ci[2] < 0 for ci in j.groupby(level=["targets.speed", "targets.count"])["diff"]
                .apply(st.ci))
    assert below == 16 and "16 of 16 feasible cells" in page
    c = ssm.load_results(results / "fig6_5.sqlite")
    j = st.paired(c, "cooperative", "noncooperative", "average_reward", st.R)
    up, _down, _ge, n = st.cells_summary(j, st.R)
    assert f"{up}/{n} cells" in page and (up, n) == (27, 27)
    assert f"pooled {st.fmt(j['diff']).split(' (n')[0]}" in page


def test_the_anytime_numbers_quoted_are_the_stores(page):
    """The equal-CPU comparison of POMCP and the reactive planner, as docs/claims.md and
    docs/chapter4.md quote it, recomputed by examples/studies/anytime.py's own functions."""
    path = ROOT / "examples" / "studies" / "anytime.py"
    spec = importlib.util.spec_from_file_location("anytime_study", path)
    anytime = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(anytime)
    results = ROOT / "docs" / "results"
    p = anytime.profile([results / "anytime_ch4.sqlite", results / "anytime_ch4_pomcp.sqlite"])
    t = anytime.table(p)
    assert set(t.cases) == {30}
    rows = {e: (oe, dm, dh) for e, _c, oe, _oc, dm, dh in anytime.equal_cpu(p, t)}
    chapter4 = (ROOT / "docs" / "chapter4.md").read_text()
    for effort, other in ((1000, 500), (3000, 1500)):
        oe, dm, dh = rows[effort]
        assert oe == other
        quoted = f"{dm:+.3f} [{dm - dh:+.3f}, {dm + dh:+.3f}]"
        assert quoted in page and quoted in chapter4, quoted


def test_the_fig_5_9_and_limits_numbers_quoted_are_the_stores(page):
    """C5's Fig. 5.9 and C7/C12's reduced Figs. 6.17-6.40 as docs/claims.md quotes them."""
    st = _study()
    results = ROOT / "docs" / "results"
    f = ssm.load_results(results / "fig5_9.sqlite")
    cells = ["targets.speed", "targets.count"]
    j = st.paired(f, "dynamic", "fixed_pattern", "average_uncertainty", cells)
    assert st.cells_summary(j, cells)[1:] == (16, 0, 16) and "16/16 feasible cells" in page
    assert int((j["diff"] > 0).sum()) == 0 and "0 of 480 pairs" in page
    r = st.paired(ssm.load_results(results / "fig6_17-6_40_quick_random.sqlite"),
                  "cooperative", "noncooperative", "average_reward", st.C12)
    quoted = {("180 m", "inf"): "+0.491 [+0.328, +0.654]", ("140 m", 30.0): "+0.060 [-0.023, +0.143]",
              ("180 m", 30.0): "+0.084 [-0.088, +0.255]", ("r_c = 5 m", 30.0): "+0.099 [+0.062, +0.137]"}
    for (cond, rng), text in quoted.items():
        assert st.fmt(r.xs((cond, rng), level=st.C12)["diff"]).startswith(text), (cond, rng)
        assert text in page, text
    e = st.paired(ssm.load_results(results / "fig6_17-6_40_quick_evasive.sqlite"),
                  "cooperative", "noncooperative", "average_uncertainty", st.C12)
    assert st.fmt(e.xs(("r_c = 5 m", 30.0), level=st.C12)["diff"], 1).startswith(
        "-4.1 [-7.1, -1.1]") and "-4.1 [-7.1, -1.1]" in page
    rel = e.xs(("140 m", "inf"), level=st.C12)
    assert round(100 * rel["diff"].mean() / rel.b.mean(), 1) == -91.5 and "-91.5 % at" in page
