"""FLYABLE / DEGRADED / NOT FLYABLE: the flyability verdict from documented thresholds.

Each criterion has two bounds: within the first the plan is flyable on that count, within
the second degraded, beyond it not flyable. An agent's verdict is its worst criterion, the
mission's its worst agent's; every criterion that is not FLYABLE gives a one-line reason.
The defaults (docs/flight.md, "The verdict") are what a survey operator would accept:

* timed coverage (the share of planned cell visits the aircraft made within the visit
  tolerance): >= 0.90 flyable, >= 0.70 degraded;
* missed monitoring visits: <= 10 % flyable, <= 30 % degraded;
* cross-track RMS to the active leg, in cells: <= 1 flyable, <= 2.5 degraded;
* time outside the arena: <= 5 % flyable, <= 20 % degraded;
* peak bank above the aircraft's bank limit (+ 2 deg for a transient): not flyable.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields, replace


class Verdict(enum.IntEnum):
    """Ordered: a larger value is worse."""

    FLYABLE = 0
    DEGRADED = 1
    NOT_FLYABLE = 2

    @property
    def label(self) -> str:
        return self.name.replace("_", " ")


@dataclass(frozen=True)
class Thresholds:
    """(flyable, degraded) bounds of each criterion (module docstring)."""

    coverage: tuple[float, float] = (0.90, 0.70)  # at least
    monitoring_missed: tuple[float, float] = (0.10, 0.30)  # at most
    cross_track_cells: tuple[float, float] = (1.0, 2.5)  # at most
    outside_arena: tuple[float, float] = (0.05, 0.20)  # at most
    bank_margin_deg: float = 2.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "bank_margin_deg":
                if not (isinstance(v, int | float) and v >= 0):
                    raise ValueError(f"threshold {f.name} = {v!r}; allowed: a number >= 0")
                continue
            ok = len(v) == 2 and all(isinstance(x, int | float) and x >= 0 for x in v)
            if ok and f.name == "coverage":
                ok = v[0] >= v[1] and v[0] <= 1
            elif ok:
                ok = v[0] <= v[1]
            if not ok:
                order = "FLYABLE >= DEGRADED, both in [0, 1]" if f.name == "coverage" else (
                    "0 <= FLYABLE <= DEGRADED")
                raise ValueError(f"threshold {f.name} = {v!r} is not allowed; allowed: two "
                                 f"numbers FLYABLE,DEGRADED with {order}")

    NAMES = ("coverage", "monitoring_missed", "cross_track_cells", "outside_arena")

    def with_text(self, text: str) -> Thresholds:
        """``"coverage=0.95,0.8"`` applied on top of these (the CLI's ``--threshold``)."""
        name, sep, values = text.partition("=")
        if not sep or name not in self.NAMES:
            raise ValueError(f"--threshold {text!r} is not allowed; allowed: NAME=FLYABLE,"
                             f"DEGRADED with NAME one of {', '.join(self.NAMES)}")
        try:
            a, b = (float(v) for v in values.split(","))
        except ValueError:
            raise ValueError(f"--threshold {text!r} is not allowed; allowed: two numbers "
                             "FLYABLE,DEGRADED, e.g. coverage=0.95,0.8") from None
        return replace(self, **{name: (a, b)})


def _at_least(v: float, bounds: tuple[float, float]) -> Verdict:
    return Verdict.FLYABLE if v >= bounds[0] else (
        Verdict.DEGRADED if v >= bounds[1] else Verdict.NOT_FLYABLE)


def _at_most(v: float, bounds: tuple[float, float]) -> Verdict:
    return Verdict.FLYABLE if v <= bounds[0] else (
        Verdict.DEGRADED if v <= bounds[1] else Verdict.NOT_FLYABLE)


def judge_agent(m: dict, cell_size: float, bank_limit_deg: float,
                th: Thresholds = Thresholds()) -> tuple[Verdict, list[str]]:
    """The verdict on one agent's metrics (:func:`flight.flyability_metrics.agent_metrics`)
    and a reason for each criterion that is not FLYABLE."""
    checks = []
    cov = m["coverage"]["timed_fraction"]
    checks.append((_at_least(cov, th.coverage),
                   f"timed coverage {100 * cov:.1f} % (flyable >= {100 * th.coverage[0]:g} %, "
                   f"degraded >= {100 * th.coverage[1]:g} %)"))
    mon = m["monitoring_visits"]
    if mon["planned"]:
        miss = mon["missed_fraction"]
        checks.append((_at_most(miss, th.monitoring_missed),
                       f"missed {mon['missed']} of {mon['planned']} monitoring visits "
                       f"({100 * miss:.0f} %; flyable <= {100 * th.monitoring_missed[0]:g} %, "
                       f"degraded <= {100 * th.monitoring_missed[1]:g} %)"))
    xt = m["cross_track_m"]["rms"] / cell_size
    checks.append((_at_most(xt, th.cross_track_cells),
                   f"cross-track RMS {m['cross_track_m']['rms']:.1f} m = {xt:.2f} cells "
                   f"(flyable <= {th.cross_track_cells[0]:g}, degraded <= "
                   f"{th.cross_track_cells[1]:g} cells)"))
    out = m["outside_arena"]["fraction"]
    checks.append((_at_most(out, th.outside_arena),
                   f"outside the arena {100 * out:.1f} % of the time, up to "
                   f"{m['outside_arena']['max_m']:.0f} m (flyable <= "
                   f"{100 * th.outside_arena[0]:g} %, degraded <= {100 * th.outside_arena[1]:g} %)"))
    bank = m.get("peak_bank_deg")
    if bank is not None and bank > bank_limit_deg + th.bank_margin_deg:
        checks.append((Verdict.NOT_FLYABLE,
                       f"peak bank {bank:.0f} deg beyond the {bank_limit_deg:g} deg bank limit "
                       f"(load factor {m['peak_load_factor']:.1f} g)"))
    verdict = max((v for v, _ in checks), default=Verdict.FLYABLE)
    return verdict, [why for v, why in checks if v is not Verdict.FLYABLE]
