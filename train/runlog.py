"""A run's ``evaluations.jsonl``: one JSON object per validation evaluation, appended line by line.

A kill can cut the last line short.  ``append_entry`` first cuts such a torn last line off (with
a warning) so that the new line never lands glued onto it, then appends the new line and flushes
it to disk; ``read_log`` skips any line that is not a JSON object (with a warning naming its
number) and reads on past it, so no later evaluation is lost to one bad line.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path


def _cut_torn_last_line(path: Path) -> None:
    with path.open("rb+") as f:
        if f.seek(0, os.SEEK_END) == 0:
            return
        f.seek(-1, os.SEEK_END)
        if f.read(1) == b"\n":
            return
        f.seek(0)
        content = f.read()
        kept = content.rfind(b"\n") + 1
        f.truncate(kept)
    warnings.warn(f"{path}: a torn last line ({len(content) - kept} bytes, a run killed mid-write) was cut off")


def append_entry(path: Path, entry: dict) -> None:
    """Append ``entry`` as one line (module docstring)."""
    if path.exists():
        _cut_torn_last_line(path)
    with path.open("a") as f:
        f.write(json.dumps(entry) + "\n")
        f.flush()
        os.fsync(f.fileno())


def read_log(path: Path) -> list[dict]:
    """The evaluations of a run, in file order; lines that are not JSON objects are skipped."""
    if not path.exists():
        return []
    entries, skipped = [], []
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        try:
            entry = json.loads(line)
        except ValueError:
            entry = None
        if isinstance(entry, dict):
            entries.append(entry)
        else:
            skipped.append(number)
    if skipped:
        warnings.warn(f"{path}: line(s) {skipped} are not evaluation records; skipped")
    return entries
