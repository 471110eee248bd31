"""Loading the aircraft models of :mod:`aircraft.spec` into JSBSim, by name.

A model name is one of three things, looked up in this order:

1. a model of ``aircraft/specs.toml``: our UAVs in ``aircraft/data`` (a JSBSim root:
   ``aircraft/NAME/NAME.xml`` and ``engine/*.xml``), JSBSim's bundled ``c172p`` in the
   jsbsim package's own root;
2. the path of an aircraft folder of one's own (it contains a ``/``, :mod:`aircraft.folders`);
3. the name of such a folder on the search path ``SSM_AIRCRAFT_PATH``.
"""

from __future__ import annotations

from pathlib import Path

import jsbsim

from aircraft.folders import find_folder, folder_spec, search_path_models
from aircraft.jsbsim_load import FT, JSBSIM_ROOT, LB, LBF, SLUG_FT2, open_model
from aircraft.spec import AircraftSpec, all_specs

__all__ = ["DATA_ROOT", "FT", "LB", "LBF", "SLUG_FT2", "available_models", "get_spec",
           "load_fdm", "model_root", "open_model"]

#: JSBSim root holding this project's aircraft and engines.
DATA_ROOT = Path(__file__).with_name("data")


def available_models() -> tuple[str, ...]:
    """The names :func:`get_spec` and :func:`load_fdm` accept without a path: the models
    of specs.toml, then those on the search path, each sorted."""
    own = sorted(all_specs())
    return tuple(own + sorted(set(search_path_models()) - set(own)))


def get_spec(name: str) -> AircraftSpec:
    """The spec of model ``name`` (module docstring); an unknown name raises ValueError
    listing the known ones, a bad aircraft folder one naming what is wrong."""
    specs = all_specs()
    if name in specs:
        return specs[name]
    folder = find_folder(name)
    if folder is None:
        raise ValueError(
            f"unknown aircraft model {name!r}; available: {', '.join(available_models())}, "
            "or the path of an aircraft folder of your own (docs/aircraft.md)"
        )
    return folder_spec(folder)


def model_root(spec: AircraftSpec) -> Path:
    """The JSBSim root directory the model (or, for an aircraft folder, its fallback
    engines and systems) is loaded from."""
    return DATA_ROOT if spec.root == "project" else JSBSIM_ROOT


def model_location(spec: AircraftSpec) -> Path:
    """Where the model's own files are: its folder."""
    if spec.folder:
        return Path(spec.folder)
    return model_root(spec) / "aircraft" / spec.name


def load_fdm(name: str, dt: float = 1.0 / 120.0) -> tuple[jsbsim.FGFDMExec, AircraftSpec]:
    """A fresh ``FGFDMExec`` with model ``name`` loaded, integration step ``dt`` (s).

    JSBSim's start-up chatter is captured (and quoted if loading fails) instead of being
    printed, so that a sweep's console shows only its own progress.
    """
    spec = get_spec(name)
    fdm = open_model(model_root(spec), spec.name,
                     Path(spec.folder).parent if spec.folder else None)
    fdm.set_dt(dt)
    return fdm, spec
