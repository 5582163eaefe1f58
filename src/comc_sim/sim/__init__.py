"""One SUMO run, and what is read from it.

The facade over libsumo/TraCI and its step loop (the only libsumo and traci importer), the plain
``sumo`` runner, the run folder's files, the raw records and the metrics derived from them, and
Edie's time-space cells. May import the config, :mod:`comc_sim.planner`, :mod:`comc_sim.corridor`
and :mod:`comc_sim.controllers` (the facade protocol the runner implements); never plots or
experiments.
"""
