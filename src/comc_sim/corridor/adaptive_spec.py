"""Settings of the adaptive CoMC controller (``[adaptive]`` in a scenario).

Detectors, estimator windows, re-planning and the activation rule (docs/adaptive.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from comc_sim.config import ConfigError

OFF_MODES = ("base", "virtual-platoon", "fifo-optimal")
"""What ``[adaptive] off_mode`` may name."""

COMPARE_WITH = ("off-mode", "base")
"""What ``[adaptive] compare_with`` may name."""


@dataclass(frozen=True)
class AdaptiveSpec:
    """Where the loops are, how their counts are smoothed, when the plan changes, when CoMC runs."""

    loop_period_s: float = field(default=60.0, metadata={"range": (1.0, 900.0), "unit": "s"})
    """Interval of the estimator's induction loops (each interval's count and mean speed is read once)."""
    main_loop_x_m: float = field(default=-1500.0, metadata={"range": (-20000.0, -100.0), "unit": "m"})
    """Mainline loop, upstream of MP (m from MP, negative): beyond F's braking and the merge's queue."""
    ramp_loop_x_m: float = field(default=-690.0, metadata={"range": (-5000.0, -10.0), "unit": "m"})
    """Ramp loop just after the ramp entry (m from MP, negative): upstream of any queue at WP (a queue
    over a loop counts in bursts; the queue is kept off the ramp's first metres, :mod:`.gate`)."""
    ramp_entry_count: bool = True
    """Count the ramp's arrivals where they enter the ramp (the vehicles inserted there, as a loop at
    the entrance from the arterial would), not at the ramp loop: a queue standing over the loop
    blinds it, the plan is then made for too little ramp demand and the queue grows further
    (docs/adaptive.md). Vehicles that cannot enter because the queue reaches the entry count as
    arrived when they are due (a detector upstream of the spill-back): without them a full ramp
    read as its discharge, 36-288 veh/h against 500 demanded on the peak. The ramp loop still
    gives the mean speed."""
    plan_window_s: float = field(default=300.0, metadata={"range": (60.0, 3600.0), "unit": "s"})
    """Rolling window of the flow estimates a change of demand is detected from (and of the trace's
    estimates)."""
    regime_window_s: float = field(default=1800.0, metadata={"range": (60.0, 7200.0), "unit": "s"})
    """Longest window of the plan's input flows: after a detected change they are estimated from the
    data since the change, a window that grows to this."""
    activation_window_s: float = field(default=900.0, metadata={"range": (60.0, 7200.0), "unit": "s"})
    """Rolling window of the flow estimates the activation rule reads (longer: less noise)."""
    warmup_s: float = field(default=60.0, metadata={"range": (0.0, 3600.0), "unit": "s"})
    """Loop intervals ending by then are not counted (the corridor fills: the first vehicles reach the
    mainline loop after about 15 s)."""
    min_coverage_s: float = field(default=120.0, metadata={"range": (1.0, 3600.0), "unit": "s"})
    """No decision before the loops have counted this long (their uncertainty is in the rule)."""
    replan_period_s: float = field(default=60.0, metadata={"range": (1.0, 3600.0), "unit": "s"})
    """How often the plan and the activation are re-evaluated."""
    replan_rel_band: float = field(default=0.10, metadata={"range": (0.0, 1.0), "unit": ""})
    """Hysteresis: the plan's input flows change only when an estimate differs from them by more than
    this fraction ..."""
    replan_se_band: float = field(default=2.5, metadata={"range": (0.0, 10.0), "unit": "standard errors"})
    """... and by more than this many standard errors of the estimate (a detected change, placed by a
    likelihood split; the inputs then wait for a plan window of new data). Within a regime the inputs
    follow the growing window's estimate whenever it leaves the relative band."""
    swap_gain: float = field(default=0.25, metadata={"range": (0.0, 10.0), "unit": ""})
    """A new plan replaces the running one only if, by the planner's objective at the new demand, it
    cuts the running plan's delay by more than this fraction (or the running one is infeasible there)."""
    min_plan_dwell_s: float = field(default=180.0, metadata={"range": (0.0, 7200.0), "unit": "s"})
    """Shortest time between two plan changes."""
    activation_z: float = field(default=1.5, metadata={"range": (0.0, 5.0), "unit": "standard errors"})
    """The rule reads the predicted benefit at the flows this many standard errors below the estimates
    to switch on (tuned on seeds 401-405, docs/adaptive.md) ..."""
    off_z: float = field(default=0.0, metadata={"range": (0.0, 5.0), "unit": "standard errors"})
    """... and at the flows this many standard errors above them to switch off (0: the estimates)."""
    dispersion_aware: bool = True
    """The activation rule's standard errors scaled by the loop counts' measured index of dispersion
    (at least Poisson's; :func:`comc_sim.controllers.adaptive.estimator.dispersion`). The change
    detection keeps Poisson's, so that it follows a step as fast."""
    on_benefit_s: float = field(default=1.0, metadata={"range": (-1000.0, 1000.0), "unit": "s"})
    """Switch on when the predicted overall-delay benefit over uncontrolled merging exceeds this."""
    fast_on_benefit_s: float = field(default=30.0, metadata={"range": (-1000.0, 1000.0), "unit": "s"})
    """Switch on sooner, from the plan window's estimates (``fast_on_z`` standard errors low), where
    the predicted benefit is this large (a demand surge towards breakdown: the activation window lags;
    in 2C the mainline breaks down within minutes). 30 s: far above what a 1A hour's high 5-minute
    window predicts (10 s switched 1A on)."""
    fast_on_z: float = field(default=0.75, metadata={"range": (0.0, 5.0), "unit": "standard errors"})
    """The fast switch-on reads the plan window's estimates this many standard errors low."""
    off_benefit_s: float = field(default=0.0, metadata={"range": (-1000.0, 1000.0), "unit": "s"})
    """Switch off (hand the corridor back) when it falls below this."""
    min_switch_dwell_s: float = field(default=300.0, metadata={"range": (0.0, 7200.0), "unit": "s"})
    """Shortest time between switching CoMC on and off."""
    service_backlog_platoons: float = field(default=1.0, metadata={"range": (0.0, 10.0), "unit": "platoons"})
    """Switch CoMC off at once, whatever ``min_switch_dwell_s``, when at least this many of the
    running plan's platoons (n vehicles each) wait to enter the ramp: the queue has reached the entry
    and a platoon's worth more is waiting, so the cycles serve less than the demand. The off mode
    serves the ramp; CoMC may switch on again once nobody waits to enter (docs/adaptive.md). 0:
    never. Only with a per-vehicle ``off_mode``: handed to SUMO's own merging (``base``) the
    saturated corridor broke down (steady 2C: 37.5 -> 103.6 s overall, 0 -> 14 collisions)."""
    off_mode: str = "virtual-platoon"
    """What merges while CoMC is off: a per-vehicle strategy, ``virtual-platoon`` or ``fifo-optimal``
    (docs/strategies.md), which needs a corridor of CAVs on one mainline lane, or ``base``, SUMO's
    own merging (set it for mixed traffic and more lanes). ``virtual-platoon`` by the measurements:
    on the paper's corridor it has the least delay of every strategy in all six scenarios
    (results/strategies), where ``base`` has 44 % more in 1A and emergency brakes."""
    compare_with: str = "off-mode"
    """What the activation rule's predicted benefit is over: ``off-mode``, the off mode's measured
    delay (the benefit table of ``off_mode``), or ``base``, uncontrolled merging's (the table of
    ``base``, whatever merges while CoMC is off)."""
    warm_start: bool = False
    """Start with CoMC on, from the first step, for the demand the scenario declares (a time-of-day
    table's) where the benefit table says CoMC pays; the loops take over from the first decision
    (:mod:`comc_sim.controllers.adaptive.warm`, docs/adaptive.md)."""

    def validate(self) -> None:
        """Hysteresis the right way round; windows that hold at least one loop interval; a known off mode."""
        if self.off_mode not in OFF_MODES:
            raise ConfigError(f"off_mode = {self.off_mode!r}; allowed {', '.join(OFF_MODES)}")
        if self.compare_with not in COMPARE_WITH:
            raise ConfigError(f"compare_with = {self.compare_with!r}; allowed {', '.join(COMPARE_WITH)}")
        if self.fast_on_benefit_s < self.on_benefit_s:
            raise ConfigError(
                f"fast_on_benefit_s = {self.fast_on_benefit_s:g} s is below on_benefit_s = "
                f"{self.on_benefit_s:g} s; allowed fast_on_benefit_s >= on_benefit_s"
            )
        if self.off_benefit_s > self.on_benefit_s:
            raise ConfigError(
                f"off_benefit_s = {self.off_benefit_s:g} s is above on_benefit_s = {self.on_benefit_s:g} s; "
                "allowed off_benefit_s <= on_benefit_s"
            )
        windows = (
            ("plan_window_s", self.plan_window_s),
            ("activation_window_s", self.activation_window_s),
            ("regime_window_s", self.regime_window_s),
        )
        for key, value in windows:
            if value < self.loop_period_s:
                raise ConfigError(
                    f"{key} = {value:g} s is shorter than loop_period_s = {self.loop_period_s:g} s; "
                    f"allowed [{self.loop_period_s:g}, 7200] s"
                )
