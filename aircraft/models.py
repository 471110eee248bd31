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
    loads goes to a scratch folder removed at exit."""
    with captured_log() as log:
        fdm = jsbsim.FGFDMExec(str(root))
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
