"""Figures (Figs. 5-9, the calibration, the benefit map, the sweeps): the only matplotlib importer.

Plots read tables (metrics, reports' frames), never the simulator. May import the config,
:mod:`comc_sim.planner`, :mod:`comc_sim.corridor`, :mod:`comc_sim.controllers` (names only) and
:mod:`comc_sim.sim` (its pure table helpers); never an experiment or the command line.
"""
