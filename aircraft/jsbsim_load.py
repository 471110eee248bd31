"""Opening a JSBSim model quietly, from JSBSim's layout of folders.

Every ``FGFDMExec`` gets its own logger-free quiet setup, so several aircraft can live in
one process (one executive each) without interleaving console output. A model is found
either in a JSBSim root (``ROOT/aircraft/NAME/NAME.xml``, engines in ``ROOT/engine``) or,
for an aircraft folder of one's own, as ``AIRCRAFT_PATH/NAME/NAME.xml`` with its own
``Engines/`` and ``Systems/`` subfolders searched first (JSBSim's rule) and JSBSim's bundled
``engine/`` and ``systems/`` after them.
"""

from __future__ import annotations

import atexit
import math
import shutil
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import jsbsim
import numpy as np

from aircraft.jsbsim_log import captured_log

FT = 0.3048  # m per ft: JSBSim's native units are English
LBF = 4.4482216152605  # N per lbf
LB = 0.45359237  # kg per lb (mass)
SLUG_FT2 = 1.3558179483314  # kg m^2 per slug ft^2

#: The root of the aircraft, engines and systems bundled with the jsbsim package.
JSBSIM_ROOT = Path(jsbsim.get_default_root_dir())


def open_model(root: Path, name: str, aircraft_path: Path | None = None) -> jsbsim.FGFDMExec:
    """A fresh, quiet ``FGFDMExec`` with model ``name`` loaded from the JSBSim root ``root``
    (or from ``aircraft_path/name/`` with ``root``'s engines and systems as the fallback).

    A model's own ``<output>`` directives (c172x logs to JSBout172B.csv) are switched off:
    they would print "unable to open" lines, or write CSV files into the model's root --
    the installed jsbsim package -- wherever it is writable. What JSBSim opens while it
    loads goes to a scratch folder removed at exit. A model that gives no
    ``<alphalimits>`` gets those of its lift curve (:func:`lift_curve`)."""
    fdm = _quiet_load(str(root), name, str(aircraft_path or ""))
    try:
        run_ic(fdm)
    except jsbsim.BaseError as e:  # e.g. a property only a host such as FlightGear defines
        raise ValueError(
            f"JSBSim cannot initialise aircraft model {name!r}: {str(e).strip()}; allowed: a "
            "model whose properties are all its own or JSBSim's") from None
    if fdm["aero/alpha-max-rad"] <= 0.0:  # no <alphalimits>: the stall check and FGTrim need them
        curve = lift_curve(str(root), name, str(aircraft_path or ""))
        fdm["aero/alpha-min-rad"], fdm["aero/alpha-max-rad"] = curve.alpha_min, curve.alpha_max
    return fdm


def run_ic(fdm: jsbsim.FGFDMExec) -> None:
    """``fdm.run_ic()`` with its console messages captured: JSBSim re-opens a model's own
    output files at every ``run_ic`` and, the file being open already, prints "unable to
    open the file" each time (c172x), even with the output disabled."""
    with captured_log():
        fdm.run_ic()


@dataclass(frozen=True)
class LiftCurve:
    """A model's lift curve with the controls neutral, and its first peak (the stall)."""

    alpha_deg: tuple[float, ...]  # the angles of attack sampled
    cl: tuple[float, ...]  # C_L at each
    alpha_min: float  # rad, the trough before the peak (the negative stall)
    alpha_max: float  # rad, the peak: the first angle above 0 that the next 2 deg do not beat

    def cl_max(self, alpha_max: float | None = None) -> float:
        """The highest C_L up to ``alpha_max`` (rad; default: the curve's own peak) -- a
        model's declared stall angle, where it gives one, is where its stall check acts."""
        top = math.degrees(self.alpha_max if alpha_max is None else alpha_max)
        return max(c for a, c in zip(self.alpha_deg, self.cl, strict=True) if a <= top + 1e-9)


_LIFT_AIRSPEED_KTS = 60.0  # the lift curve's shape hardly depends on it (no Mach effects)
_ALPHA_GRID_DEG = np.arange(-20.0, 40.01, 0.25)
_PEAK_WINDOW = 8  # samples (2 deg) after a peak that must all lie below it


@lru_cache(maxsize=32)
def lift_curve(root: str, name: str, aircraft_path: str = "") -> LiftCurve:
    """The lift curve of model ``name`` (C_L from JSBSim's own aerodynamics, the wind-axis
    lift over qbar S, at every 0.25 deg from -20 to 40 deg, at 60 kt and 3000 ft) and its
    first peak: the stall of a model that gives no ``<alphalimits>``, and its C_L max.
    The *first* peak, because some tables rise again far beyond the stall (c172x's, towards
    flat-plate lift). For JSBSim's c172p, which gives its limits (-5.0, 16.0 deg), the peak
    is at 16.0 deg (tests/aircraft/test_model_outputs.py). A curve without a peak below
    40 deg is refused with a one-line error naming the property to add."""
    fdm = _quiet_load(root, name, aircraft_path)
    fdm["ic/h-sl-ft"] = 3000.0
    fdm["ic/vt-kts"] = _LIFT_AIRSPEED_KTS
    cl = []
    for a in _ALPHA_GRID_DEG:
        fdm["ic/alpha-deg"] = float(a)
        run_ic(fdm)
        cl.append(fdm["forces/fwz-aero-lbs"] / (fdm["aero/qbar-psf"] * fdm["metrics/Sw-sqft"]))
    cl = np.array(cl)
    peaks = [i for i in range(len(cl) - _PEAK_WINDOW)
             if _ALPHA_GRID_DEG[i] > 0.0 and cl[i] > cl[i + 1:i + 1 + _PEAK_WINDOW].max()]
    if not peaks:
        raise ValueError(
            f"aircraft model {name!r} gives no <alphalimits> (aero/alpha-max-rad is 0) and its "
            f"lift curve has no peak between 0 and {_ALPHA_GRID_DEG[-1]:g} deg; allowed: a "
            "model with <alphalimits> in its <aerodynamics>")
    top = peaks[0]
    low = int(np.argmin(cl[:top]))
    return LiftCurve(tuple(float(a) for a in _ALPHA_GRID_DEG), tuple(float(c) for c in cl),
                     float(np.radians(_ALPHA_GRID_DEG[low])),
                     float(np.radians(_ALPHA_GRID_DEG[top])))


def _quiet_load(root: str, name: str, aircraft_path: str) -> jsbsim.FGFDMExec:
    """Model ``name`` in a fresh executive, its chatter captured (quoted if loading fails)
    and its output directives off."""
    with captured_log() as log:
        fdm = jsbsim.FGFDMExec(root)
        fdm.set_debug_level(0)
        fdm.set_output_path(str(_output_sink()))
        if aircraft_path:
            ok = fdm.load_model_with_paths(name, aircraft_path, str(Path(root) / "engine"),
                                           str(Path(root) / "systems"), True)
        else:
            ok = fdm.load_model(name)
    if not ok:
        where = Path(aircraft_path) / name if aircraft_path else root
        tail = "; ".join(log.lines(jsbsim.LogLevel.WARN)[-3:]) or "no message"
        raise ValueError(f"JSBSim could not load aircraft model {name!r} from {where}: {tail}")
    fdm.disable_output()
    return fdm


@lru_cache(maxsize=1)
def _output_sink() -> Path:
    sink = Path(tempfile.mkdtemp(prefix="ssm-jsbsim-output-"))
    atexit.register(shutil.rmtree, sink, True)
    return sink
