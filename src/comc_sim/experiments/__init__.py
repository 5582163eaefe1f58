"""Experiments over many runs.

Batches and their worker processes, the report (Tables V and VI, Figs. 5-9), the regression
reference, the driver-behaviour calibration, the benefit map, the penetration sweep, the adaptive
results and the one command that regenerates every result. May import every domain below it
(config, planner, corridor, controllers, sim, plots); only the command line imports it.
"""
