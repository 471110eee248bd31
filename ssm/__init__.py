"""Simultaneous search and monitoring (SSM) by UAVs: the planning side of the thesis.

Models of chapter 3 (grid world, targets, sensing, beliefs), the planners of chapters 4-6
and the closed-loop simulation. Vehicles plug in through the protocol in :mod:`ssm.vehicle`;
only the composition root (:mod:`ssm.build`) and the CLI know the flight, MAVLink and
aircraft sides.

The public API (docs/api.md) is what ``__all__`` names::

    import ssm
    result = ssm.run("examples/chapter4_case_study.toml", seed=1)
    result.series.reward.mean()

Everything else is internal and may change.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["RunResult", "__version__", "load_experiment", "load_results", "load_run",
           "load_scenario", "run", "run_sweep"]


def __getattr__(name: str):
    # the API pulls in pandas and the planners: loaded on first use, so that importing a
    # model module (ssm.grid, ...) stays light
    if name in __all__:
        from ssm import api

        return getattr(api, name)
    raise AttributeError(f"module 'ssm' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
