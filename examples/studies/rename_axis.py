"""Rename an axis of a committed results store after its experiment file renamed it, without
running anything again -- and only when that is provably the same experiment.

    python examples/studies/rename_axis.py STORE OLD_FILE NEW_FILE OLD_AXIS NEW_AXIS

OLD_FILE is the experiment file the store was made from (e.g. ``git show REV:path``
written beside the new one, so its relative scenario path resolves), NEW_FILE the renamed
one. The store is rewritten only if OLD_FILE's identity is the store's, and every case of
the new file, its axis renamed back, has the same scenario document and the same seed as
the old file's case: then every stored row is what the new file would have computed, and
only its key, its cell and the store's identity and experiment record change (one
transaction). Anything else is refused with the first difference. Used for issue 46's
``r_c`` -> ``turn_radius`` (docs/results/README.md).
"""

from __future__ import annotations

import json
import sqlite3
import sys

from ssm.experiment import load_experiment
from ssm.sweep import experiment_record


def _renamed(cell: dict, old: str, new: str) -> dict:
    return {(new if k == old else k): v for k, v in cell.items()}


def main(argv: list[str]) -> int:
    if len(argv) != 5:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    store, old_file, new_file, old_axis, new_axis = argv
    old_exp, new_exp = load_experiment(old_file), load_experiment(new_file)
    conn = sqlite3.connect(store)
    meta = dict(conn.execute("SELECT key, value FROM meta"))
    if meta["identity"] != old_exp.identity():
        print(f"{old_file} is not the experiment of {store} (identity "
              f"{old_exp.identity()[:12]}, the store's {meta['identity'][:12]})", file=sys.stderr)
        return 1
    cases = json.loads(meta["experiment"])["cases"]
    old_cases = {c.key: c for c in old_exp.case_list(cases)}
    new_by_old_key = {}
    for c in new_exp.case_list(cases):
        key = json.dumps({"cell": _renamed(c.cell, new_axis, old_axis), "planner": c.planner,
                          "case": c.index}, sort_keys=True, separators=(",", ":"))
        o = old_cases.get(key)
        if o is None:
            print(f"the new file's case {c.key} has no case in the old file", file=sys.stderr)
            return 1
        if o.scenario != c.scenario or o.seed_words != c.seed_words:
            what = "scenario" if o.scenario != c.scenario else "seed"
            print(f"case {c.key}: the {what} differs from the old file's", file=sys.stderr)
            return 1
        new_by_old_key[key] = c
    if len(new_by_old_key) != len(old_cases):
        print(f"the old file has {len(old_cases)} cases, the new {len(new_by_old_key)}",
              file=sys.stderr)
        return 1
    rows = conn.execute("SELECT key FROM results").fetchall()
    with conn:
        for (key,) in rows:
            c = new_by_old_key[key]
            conn.execute("UPDATE results SET key = ?, cell = ? WHERE key = ?",
                         (c.key, json.dumps(c.cell, sort_keys=True), key))
        conn.execute("UPDATE meta SET value = ? WHERE key = 'identity'", (new_exp.identity(),))
        conn.execute("UPDATE meta SET value = ? WHERE key = 'experiment'",
                     (json.dumps(experiment_record(new_exp, cases), sort_keys=True),))
    conn.execute("VACUUM")
    conn.close()
    print(f"{store}: {len(rows)} rows, axis {old_axis!r} renamed {new_axis!r}; every case's "
          "scenario and seed checked equal")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
