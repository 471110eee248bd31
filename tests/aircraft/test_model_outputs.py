"""A JSBSim model's own output directives are switched off when we load it (issue "Any
fixed-wing JSBSim aircraft"): JSBSim's c172x logs to JSBout172B.csv, which went into the
installed jsbsim package (its root) wherever that was writable, or printed "unable to open"
lines a run where it was not."""

from __future__ import annotations

import os
from pathlib import Path

import jsbsim
import pytest

from aircraft.models import open_model


def _csvs(folder: Path) -> set[str]:
    return {p.name for p in folder.glob("*.csv")}


def test_a_models_own_output_files_are_not_written(tmp_path, monkeypatch) -> None:
    root = Path(jsbsim.get_default_root_dir())
    before_root = _csvs(root)
    monkeypatch.chdir(tmp_path)
    fdm = open_model(root, "c172x")
    assert fdm.get_output_filename(0).endswith("JSBout172B.csv")  # it has one
    fdm["ic/h-sl-ft"] = 3000.0
    fdm["ic/vc-kts"] = 100.0
    fdm.run_ic()
    for _ in range(240):
        fdm.run()
    # nothing beside the model (the package) or in the working directory
    assert _csvs(root) - before_root == set()
    assert os.listdir(tmp_path) == []
    # the file JSBSim opened while loading went to the scratch folder, and stayed short
    out = Path(fdm.get_output_path())
    assert out != root and out.is_dir()
    sizes = {p.name: p.stat().st_size for p in out.glob("*.csv")}
    for _ in range(240):
        fdm.run()
    assert {p.name: p.stat().st_size for p in out.glob("*.csv")} == sizes  # no more rows


def test_a_model_without_alpha_limits_gets_them_from_its_lift_curve() -> None:
    """JSBSim's J3Cub, c182 and pa28 give no <alphalimits>: aero/alpha-max-rad was 0 and the
    stall check faulted at once ("angle of attack 0.0 deg above the stall angle 0.0 deg").
    They get the angles of their lift curve's peak and trough; on c172p, which declares its
    stall angle (16.04 deg), the same derivation finds the peak at 16 deg."""
    import math

    from aircraft.jsbsim_load import lift_curve

    root = Path(jsbsim.get_default_root_dir())
    c172p = open_model(root, "c172p")
    assert math.degrees(c172p["aero/alpha-max-rad"]) == pytest.approx(16.04, abs=0.01)  # its own
    curve = lift_curve(str(root), "c172p")
    hi = curve.alpha_max
    assert math.degrees(hi) == pytest.approx(16.04, abs=0.5)
    # its C_L max, the number an aircraft folder's stall speed rests on, is specs.toml's
    from aircraft.models import get_spec

    assert curve.cl_max(c172p["aero/alpha-max-rad"]) == pytest.approx(get_spec("c172p").cl_max,
                                                                       rel=2e-3)
    for name, stall in (("J3Cub", 15.0), ("c182", 16.0), ("pa28", 18.0)):
        fdm = open_model(root, name)
        hi = math.degrees(fdm["aero/alpha-max-rad"])
        lo = math.degrees(fdm["aero/alpha-min-rad"])
        assert hi == pytest.approx(stall, abs=0.5), name
        assert -25.0 < lo < 0.0, name
        # the peak is the lift curve's: C_L there beats C_L 2 deg either side
        fdm["ic/h-sl-ft"], fdm["ic/vt-kts"] = 3000.0, 60.0

        def cl(deg: float, fdm=fdm) -> float:
            fdm["ic/alpha-deg"] = deg
            fdm.run_ic()
            return fdm["forces/fwz-aero-lbs"] / (fdm["aero/qbar-psf"] * fdm["metrics/Sw-sqft"])

        assert cl(hi) > cl(hi - 2.0) and cl(hi) > cl(hi + 2.0), name
