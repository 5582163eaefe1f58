"""SUMO's message log of a run (``sumo.log``): its warnings counted by kind for ``summary.json``.

SUMO prints its warnings on the console as well; the runner keeps the console quiet (unless asked
to be verbose) and the log holds every message.
"""

from __future__ import annotations

import re
from pathlib import Path

WARNING_KINDS = (
    ("column_format", re.compile(r"Column based formats are still experimental")),
    ("emergency_braking", re.compile(r"performs emergency braking")),
    ("emergency_stop", re.compile(r"performs emergency stop")),
    ("collision", re.compile(r"collision", re.IGNORECASE)),
    ("teleport", re.compile(r"Teleporting vehicle")),
)
"""Kinds of SUMO warning and the text that tells them apart; any other warning counts as ``other``."""

WARNING_PREFIX = "Warning: "
"""How SUMO starts a warning line."""


def warning_kind(message: str) -> str:
    """The kind of one warning message (:data:`WARNING_KINDS`, else ``other``)."""
    for kind, pattern in WARNING_KINDS:
        if pattern.search(message):
            return kind
    return "other"


def count_warnings(path: Path) -> dict[str, int]:
    """Warnings in SUMO's log by kind (only the kinds that occur; empty if there is no log)."""
    counts: dict[str, int] = {}
    if not path.is_file():
        return counts
    with path.open(encoding="utf-8", errors="replace") as log:
        for line in log:
            if line.startswith(WARNING_PREFIX):
                kind = warning_kind(line)
                counts[kind] = counts.get(kind, 0) + 1
    return dict(sorted(counts.items()))
