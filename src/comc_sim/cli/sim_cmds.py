"""``comc run``, ``comc network build`` and the run plots (filled in by the testbed work)."""

from __future__ import annotations
