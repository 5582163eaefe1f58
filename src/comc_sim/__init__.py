"""comc-sim: Coordinative Merging Control (CoMC) of CAVs at freeway on-ramps, on Eclipse SUMO."""

__version__ = "0.1.0"
