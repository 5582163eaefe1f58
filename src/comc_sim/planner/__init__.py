"""The analytical model of the paper's Sections II-III.

Its inputs (Table III), the W99 fundamental diagram (eq. 26), the plan's quantities, the optimiser
(eqs. 1-32) and the curves of Figs. 5-6, its extension to N mainline lanes with courtesy lane
changes, and their brute-force checks. Pure maths: imports :mod:`comc_sim.config` and nothing else
of the package (no SUMO, no pandas).
"""
