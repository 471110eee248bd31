"""A run folder's own copy of its scenario, so that it reads the same from any folder.

``ssm run`` writes ``scenario.json`` (the validated document with the command line's
overrides applied) beside ``summary.json``; :func:`scenario_of_run` reads it back for
``ssm fly`` and ``ssm export``. A folder written before runs kept that copy falls back to
the scenario path its summary names, and where that path does not resolve from here the
error says so instead of silently taking defaults.
"""

from __future__ import annotations

import json
from pathlib import Path

from ssm.scenario import Scenario, load_scenario, scenario_from_dict
from ssm.validation import ConfigError

SCENARIO_FILE = "scenario.json"


def write_run_scenario(folder: Path, scenario: Scenario) -> Path:
    """Write ``scenario``'s document into the run folder; returns the file."""
    path = Path(folder) / SCENARIO_FILE
    path.write_text(json.dumps(json.loads(scenario.document), indent=2) + "\n")
    return path


def scenario_of_run(folder: str | Path, explicit: str | Path | None = None) -> Scenario:
    """The scenario a run folder was made with (``explicit`` overrides it).

    Raises a one-line ConfigError when none can be found.
    """
    folder = Path(folder)
    if explicit is not None:
        return load_scenario(explicit)
    own = folder / SCENARIO_FILE
    if own.is_file():
        try:
            raw = json.loads(own.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ConfigError(f"'{own}' is not a readable scenario ({exc}); pass --scenario FILE") from None
        try:
            return scenario_from_dict(raw, str(own))
        except ConfigError as exc:
            raise ConfigError(f"{own}: {exc}") from None
    try:
        source = json.loads((folder / "summary.json").read_text()).get("source")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        source = None
    if source:
        for candidate in (Path(source), folder / source):
            if candidate.is_file():
                return load_scenario(candidate)
    raise ConfigError(
        f"'{folder}' has no {SCENARIO_FILE} and its scenario "
        f"{repr(source) if source else '(none recorded)'} is not found from here; "
        "pass --scenario FILE"
    )
