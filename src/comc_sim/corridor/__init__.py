"""The road and what drives on it.

Network geometry (SUMO's plain XML), demand and its time profiles, driver-behaviour profiles, and the
scenario file with its controllers' sections. May import :mod:`comc_sim.config` and
:mod:`comc_sim.planner`; never libsumo, a controller or anything above.
"""
