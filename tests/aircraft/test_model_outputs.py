"""A JSBSim model's own output directives are switched off when we load it (issue "Any
fixed-wing JSBSim aircraft"): JSBSim's c172x logs to JSBout172B.csv, which went into the
installed jsbsim package (its root) wherever that was writable, or printed "unable to open"
lines a run where it was not."""

from __future__ import annotations

import os
from pathlib import Path

import jsbsim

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
