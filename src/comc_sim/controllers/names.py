"""The controllers' names that reports and batches key on (the registry is ``comc_sim.controllers``)."""

PAPER_COMC = "comc-oracle"
"""The paper's CoMC: one fixed plan from the scenario's nominal demand (known beforehand)."""

ADAPTIVE_COMC = "comc"
"""Adaptive CoMC: the plan from loop estimates, re-planned, run only where it pays (docs/adaptive.md)."""

PAPER_KEYS = {PAPER_COMC: "comc", ADAPTIVE_COMC: "comc-adaptive"}
"""Controller name -> its key in ``paper-results.toml`` (the paper's CoMC is ``comc`` there; the
adaptive controller has no published numbers)."""


def paper_key(controller: str) -> str:
    """The controller's key in ``paper-results.toml`` (:data:`PAPER_KEYS`; others are their own)."""
    return PAPER_KEYS.get(controller, controller)
