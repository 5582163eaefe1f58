"""``comc plan`` and the planner plots."""

from __future__ import annotations
