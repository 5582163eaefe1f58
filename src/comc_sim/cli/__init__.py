"""The ``comc`` command line: planner, simulation, batches and plots.

Each command parses its arguments, calls one function of a domain below it and prints; nothing
imports the command line.
"""

from __future__ import annotations

from comc_sim.cli import batch_cmds, calibrate_cmds, plan_cmds, plot_cmds, sim_cmds
from comc_sim.cli.app import app
from comc_sim.sim.arrow import prefer_system_allocator

__all__ = ["app", "batch_cmds", "calibrate_cmds", "main", "plan_cmds", "plot_cmds", "sim_cmds"]


def main() -> None:
    """Entry point of the ``comc`` console script."""
    prefer_system_allocator()  # before any command imports libsumo or pyarrow
    app()
