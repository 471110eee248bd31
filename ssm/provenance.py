"""Which code and which settings made a result (issue 49, "provenance in every row").

:func:`code_version` names the code a process runs: the git commit of the checkout it is
imported from and whether its sources differ from that commit, and a hash of the sources
that make results (every module of ssm, flight, mission and aircraft, and the aircraft
models and specs), which also names an installed copy without git. :func:`resolved_settings`
is a scenario with every default filled in (the planner's included), the settings a
mission actually ran with, whatever the experiment file named.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import subprocess
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ssm", "flight", "mission", "aircraft")
# the files whose content can change a result: code, and the aircraft's models and specs
SOURCE_SUFFIXES = (".py", ".xml", ".toml")


@dataclass(frozen=True)
class CodeVersion:
    commit: str | None  # the checkout's HEAD, or None outside a git checkout
    dirty: bool  # its result-making sources differ from the commit
    sources: str  # sha256 of those sources (first 16 hex digits)

    @property
    def label(self) -> str:
        """What a reader is shown: the short commit ("5616a4d", "5616a4d+dirty"), with
        the sources' hash when the commit does not pin them."""
        if self.commit is None:
            return f"sources {self.sources[:8]}"
        short = self.commit[:7]
        return f"{short}+dirty (sources {self.sources[:8]})" if self.dirty else short

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str | None) -> CodeVersion | None:
        return None if text is None else cls(**json.loads(text))


def code_label(code: str | None) -> str:
    """The label of a row's stored code version (:meth:`CodeVersion.to_json`), "unknown"
    where none was recorded."""
    v = CodeVersion.from_json(code)
    return "unknown" if v is None else v.label


def _source_files(root: Path) -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (root / pkg).rglob("*")
                  if p.suffix in SOURCE_SUFFIXES and p.is_file()
                  and "__pycache__" not in p.parts)


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                             text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


@lru_cache(maxsize=1)
def code_version(root: Path = ROOT) -> CodeVersion:
    """The code this process runs (computed once: about 30 ms)."""
    h = hashlib.sha256()
    for p in _source_files(root):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    commit = _git(root, "rev-parse", "HEAD")
    dirty = False
    if commit is not None:
        status = _git(root, "status", "--porcelain", "--untracked-files=all", "--", *PACKAGES)
        dirty = status is None or any(
            line[3:].endswith(SOURCE_SUFFIXES) for line in status.splitlines())
    return CodeVersion(commit.strip() if commit else None, dirty, h.hexdigest()[:16])


def resolved_settings(scenario) -> dict[str, Any]:
    """``scenario`` (a :class:`ssm.scenario.Scenario`) as the mission ran it, every default
    filled in, without what differs from case to case (the seed) or only describes it
    (its source file and document)."""
    d = dataclasses.asdict(scenario)
    for key in ("seed", "source", "document"):
        d.pop(key, None)
    d["planner"]["params"] = dict(scenario.planner.params)  # by name, as a file gives them
    return d


def settings_text(scenario) -> str:
    """:func:`resolved_settings` as canonical JSON (an infinite range as ``Infinity``)."""
    return json.dumps(resolved_settings(scenario), sort_keys=True, default=str)


def settings_hash(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def settings_difference(old: str, new: str) -> str:
    """The first setting that differs between two :func:`settings_text` values, as
    "KEY OLD -> NEW" (dotted keys; '' if they are equal)."""
    def flat(d: Any, prefix: str = "") -> dict[str, Any]:
        if isinstance(d, dict):
            out: dict[str, Any] = {}
            for k, v in d.items():
                out |= flat(v, f"{prefix}{k}.")
            return out
        return {prefix[:-1]: d}

    a, b = flat(json.loads(old)), flat(json.loads(new))
    for key in sorted(a.keys() | b.keys()):
        if a.get(key) != b.get(key):
            return f"{key} {json.dumps(a.get(key))} -> {json.dumps(b.get(key))}"
    return ""
