"""SUMO's message log of a run (``sumo.log``): its warnings counted by kind for ``summary.json``.

SUMO prints its warnings on the console as well; the runner keeps the console quiet (unless asked
to be verbose) and the log holds every message.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
from collections.abc import Iterator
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


@contextlib.contextmanager
def sumo_console_quiet() -> Iterator[None]:
    """SUMO's own console messages (file descriptor 2) to nowhere; Python's stderr stays on the terminal.

    Every message SUMO prints is also in the run's ``sumo.log`` (its ``--log`` option); a progress
    bar or a Python warning written in between still reaches the console.
    """
    sys.stderr.flush()
    saved_fd = os.dup(2)
    console = os.fdopen(os.dup(saved_fd), "w", buffering=1)
    null_fd = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null_fd, 2)
    os.close(null_fd)
    python_stderr = sys.stderr
    sys.stderr = console
    try:
        yield
    finally:
        sys.stderr = python_stderr
        console.close()
        os.dup2(saved_fd, 2)
        os.close(saved_fd)
