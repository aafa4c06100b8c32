"""Write tests/data/thesis_tables_quick.json: the headline numbers of Tables 8.2-8.7 at
the quick settings, which tests/python/test_thesis_regression.py pins.

Run it (a tool, not a test: it lives outside tests/python, which pytest collects) when a change
moves a pinned number on purpose, and say in review which numbers moved and why. It checks
what it wrote (read back exactly, and the same numbers from a second computation) and exits
with an error naming the cell otherwise:

    PYTHONPATH=build/<yours>/python python tests/tools/pin_thesis_tables.py

The headline numbers are, per table and our column, the mean over the quick seeds of
RMS and max of e_X, e_Y, e_Z [m] and e_phi, e_theta, e_psi [deg]: every '<column>
mean' cell of ``experiments.thesis_table`` (the spreads and the thesis's columns are
not pinned).
"""

from __future__ import annotations

import json
import sys
from datetime import datetime, timezone
from pathlib import Path

from quadrobust import experiments

#: The quick settings of ``quadrobust reproduce --quick``: seeds and run length [s].
SEEDS = tuple(experiments.QUICK_SEEDS)
DURATION = 10.0
TABLES = ("8.2", "8.3", "8.4", "8.5", "8.6", "8.7")
PIN_FILE = Path(__file__).resolve().parents[1] / "data" / "thesis_tables_quick.json"

HEADER = {
    "what": "Headline numbers of the thesis's Tables 8.2-8.7 from our simulator at the "
            "quick settings (reproduce --quick): per table, our column -> criterion -> the "
            "mean over the seeds (RMS/Max of e_X, e_Y, e_Z in m, e_phi, e_theta, e_psi in "
            "deg). Pinned by tests/python/test_thesis_regression.py.",
    "made_by": "PYTHONPATH=build/<yours>/python python tests/tools/pin_thesis_tables.py",
    "when_it_moves": "test_thesis_regression fails when a number moves by more than its "
                     "tolerance (a change of behaviour; last-digit changes stay far "
                     "inside). If the change is intended, re-run the command above, commit "
                     "the new file with the change, and say in review which tables and "
                     "numbers moved, by how much and why. Otherwise find what moved them.",
}


def headline_numbers(frame) -> dict:
    """{our column label: {criterion row: mean}} of one ``thesis_table`` frame."""
    return {column[: -len(" mean")]: {row: float(frame.loc[row, column]) for row in frame.index}
            for column in frame.columns if column.endswith(" mean")}


def compute(tables=TABLES, workers=None) -> dict:
    """{table: headline_numbers(thesis_table(table, quick settings))}."""
    return {t: headline_numbers(experiments.thesis_table(t, seeds=SEEDS, duration=DURATION,
                                                         workers=workers))
            for t in tables}


def write(path: Path = PIN_FILE) -> Path:
    from quadrobust import provenance

    versions = provenance.software_versions()
    header = dict(HEADER, settings={"seeds": list(SEEDS), "duration_s": DURATION},
                  generated=datetime.now(timezone.utc).isoformat(timespec="seconds"),
                  git_commit=versions.get("git_commit"), git_dirty=versions.get("git_dirty"),
                  quadrobust=versions.get("quadrobust"), compiler=" ".join(
                      str(versions.get(k)) for k in ("compiler", "compiler_version")))
    tables = compute()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"header": header, "tables": tables}, indent=1) + "\n")
    check(path, tables)
    return path


def check(path: Path, tables: dict) -> None:
    """Refuse to leave a pin file the regression test could not trust: the file must read
    back to exactly what was computed, and a second computation (other thread timing,
    same seeds) must give the same numbers bit for bit; otherwise the pins would move with
    scheduling. Raises SystemExit naming the first cell that differs."""
    written = json.loads(path.read_text())["tables"]
    again = compute()
    for name, source in (("the file read back", written), ("a second computation", again)):
        for table, columns in tables.items():
            for column, rows in columns.items():
                for row, value in rows.items():
                    other = source.get(table, {}).get(column, {}).get(row)
                    if other != value:
                        raise SystemExit(f"{path}: Table {table}, {column!r}, {row!r}: {value!r} "
                                         f"computed, {other!r} in {name}; the pins are not reproducible")


if __name__ == "__main__":
    print(write(Path(sys.argv[1]) if len(sys.argv) > 1 else PIN_FILE))
