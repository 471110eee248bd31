"""Loading the aircraft models of :mod:`aircraft.spec` into JSBSim.

Our UAVs live in ``aircraft/data`` (a JSBSim root: ``aircraft/NAME/NAME.xml`` and
``engine/*.xml``); JSBSim's bundled aircraft (``c172p``) in the jsbsim package's own
root. Every ``FGFDMExec`` gets its own logger-free quiet setup, so several aircraft can
live in one process (one executive each) without interleaving console output.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from functools import lru_cache
from pathlib import Path

import jsbsim
import numpy as np

from aircraft.jsbsim_log import captured_log
from aircraft.spec import AircraftSpec, all_specs

#: JSBSim root holding this project's aircraft and engines.
DATA_ROOT = Path(__file__).with_name("data")

FT = 0.3048  # m per ft: JSBSim's native units are English
LBF = 4.4482216152605  # N per lbf
SLUG_FT2 = 1.3558179483314  # kg m^2 per slug ft^2


def available_models() -> tuple[str, ...]:
    """Names that :func:`get_spec` and :func:`load_fdm` accept, sorted."""
    return tuple(sorted(all_specs()))


def get_spec(name: str) -> AircraftSpec:
    """The spec of model ``name``; an unknown name raises ValueError listing the known ones."""
    specs = all_specs()
    if name not in specs:
        raise ValueError(
            f"unknown aircraft model {name!r}; available: {', '.join(available_models())}"
        )
    return specs[name]


def model_root(spec: AircraftSpec) -> Path:
    """The JSBSim root directory the model is loaded from."""
    if spec.root == "project":
        return DATA_ROOT
    return Path(jsbsim.get_default_root_dir())


def load_fdm(name: str, dt: float = 1.0 / 120.0) -> tuple[jsbsim.FGFDMExec, AircraftSpec]:
    """A fresh ``FGFDMExec`` with model ``name`` loaded, integration step ``dt`` (s).

    JSBSim's start-up chatter is captured (and quoted if loading fails) instead of being
    printed, so that a sweep's console shows only its own progress.
    """
    spec = get_spec(name)
    fdm = open_model(model_root(spec), name)
    fdm.set_dt(dt)
    return fdm, spec


def open_model(root: Path, name: str) -> jsbsim.FGFDMExec:
    """A fresh, quiet ``FGFDMExec`` with model ``name`` of the JSBSim root ``root`` loaded.

    A model's own ``<output>`` directives (c172x logs to JSBout172B.csv) are switched off:
    they would print "unable to open" lines, or write CSV files into the model's root --
    the installed jsbsim package -- wherever it is writable. What JSBSim opens while it
    loads goes to a scratch folder removed at exit. A model that gives no
    ``<alphalimits>`` gets those of its lift curve (:func:`lift_curve_limits`)."""
    fdm = _quiet_load(str(root), name)
    if fdm["aero/alpha-max-rad"] <= 0.0:  # no <alphalimits>: the stall check and FGTrim need them
        lo, hi = lift_curve_limits(str(root), name)
        fdm["aero/alpha-min-rad"], fdm["aero/alpha-max-rad"] = lo, hi
    return fdm


_LIFT_AIRSPEED_KTS = 60.0  # the lift curve's shape hardly depends on it (no Mach effects)
_ALPHA_GRID_DEG = np.arange(-20.0, 40.01, 0.25)


@lru_cache(maxsize=32)
def lift_curve_limits(root: str, name: str) -> tuple[float, float]:
    """(alpha_min, alpha_max) in rad of model ``name``: the angles of attack of the lift
    curve's trough and peak with the controls neutral (C_L from JSBSim's own aerodynamics,
    the wind-axis lift over qbar S, at every 0.25 deg from -20 to 40 deg, at 60 kt and
    3000 ft), for a model that gives no ``<alphalimits>``. For JSBSim's c172p, which gives
    them (-5.0, 16.0 deg), its peak is at 16.0 deg (tests/aircraft/test_model_outputs.py).
    A curve without a peak below 40 deg is refused with a one-line error naming the
    property to add."""
    fdm = _quiet_load(root, name)
    fdm["ic/h-sl-ft"] = 3000.0
    fdm["ic/vt-kts"] = _LIFT_AIRSPEED_KTS
    cl = []
    for a in _ALPHA_GRID_DEG:
        fdm["ic/alpha-deg"] = float(a)
        fdm.run_ic()
        cl.append(fdm["forces/fwz-aero-lbs"] / (fdm["aero/qbar-psf"] * fdm["metrics/Sw-sqft"]))
    cl = np.array(cl)
    top = int(np.argmax(cl))
    if top in (0, len(cl) - 1):
        raise ValueError(
            f"aircraft model {name!r} gives no <alphalimits> (aero/alpha-max-rad is 0) and its "
            f"lift curve has no peak between {_ALPHA_GRID_DEG[0]:g} and "
            f"{_ALPHA_GRID_DEG[-1]:g} deg; allowed: a model with <alphalimits> in its "
            "<aerodynamics>")
    low = int(np.argmin(cl[:top]))  # the trough before the peak: the negative stall
    return float(np.radians(_ALPHA_GRID_DEG[low])), float(np.radians(_ALPHA_GRID_DEG[top]))


def _quiet_load(root: str, name: str) -> jsbsim.FGFDMExec:
    """Model ``name`` of root ``root`` in a fresh executive, its chatter captured (quoted if
    loading fails) and its output directives off."""
    with captured_log() as log:
        fdm = jsbsim.FGFDMExec(root)
        fdm.set_debug_level(0)
        fdm.set_output_path(str(_output_sink()))
        ok = fdm.load_model(name)
    if not ok:
        tail = "; ".join(log.lines(jsbsim.LogLevel.WARN)[-3:]) or "no message"
        raise ValueError(f"JSBSim could not load aircraft model {name!r} from {root}: {tail}")
    fdm.disable_output()
    return fdm


@lru_cache(maxsize=1)
def _output_sink() -> Path:
    sink = Path(tempfile.mkdtemp(prefix="ssm-jsbsim-output-"))
    atexit.register(shutil.rmtree, sink, True)
    return sink
