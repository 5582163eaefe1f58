"""The adaptive CoMC controller: estimate the traffic state, re-plan, switch CoMC on and off.

Every ``loop_period_s`` it reads two induction loops (upstream on the mainline, at the ramp entry)
and every ``replan_period_s`` it

1. estimates mainline flow and ramp rate over ``plan_window_s`` and ``activation_window_s``
   (:mod:`.estimator`), with their Poisson standard errors;
2. re-plans from the plan-window estimates (:func:`comc_sim.planner.model.plan_for`), keeping the plan's
   input flows unless an estimate left them by more than the hysteresis band, at most once per
   ``min_plan_dwell_s``;
3. decides whether CoMC runs (:mod:`.activation`): the predicted benefit over uncontrolled merging
   at the cautious flows must exceed ``on_benefit_s`` to switch on, at the generous ones fall below
   ``off_benefit_s`` to switch off, and the plan must be feasible on the corridor.

CoMC itself is :class:`~comc_sim.controllers.comc.CoMCController`, created at the first switch-on. A
new plan is swapped in only between cycles (no new cycle is begun while one is pending); switching
off, the running cycles finish, then the ramp queue is handed back (:mod:`.replan`). It reads only
the loops and what the CoMC controller itself reads.

On a freeway of N > 1 lanes (docs/multilane.md) the mainline loop is one loop a lane, where the lane
discipline begins (:data:`~comc_sim.controllers.comc.lanes.ENTRY_CLEAR_M` after the entry): there the
lanes carry the flows the merge lane's plan is for, before any courtesy move. The estimated mainline
flow is the lanes' total, split by the lanes' measured shares; the plan is the merge lane's with its
courtesy flow (:func:`comc_sim.planner.multilane.plan_lanes`), and CoMC runs with the multi-lane
rules (:class:`~comc_sim.controllers.comc.lanes.MultiLane`), given up while it is off. The activation
rule reads the benefit table measured on N lanes (:func:`.activation.benefit_file`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import Enum

import pandas as pd

from comc_sim.controllers.adaptive.activation import BenefitMap, decide, load_benefit
from comc_sim.controllers.adaptive.estimator import Estimate, Interval, LoopEstimator, lanes_total
from comc_sim.controllers.adaptive.inherited import InheritedRamp
from comc_sim.controllers.adaptive.off_mode import OffMode
from comc_sim.controllers.adaptive.regime import Regime
from comc_sim.controllers.adaptive.room import plan_that_fits, ramp_places
from comc_sim.controllers.adaptive.service import RampService
from comc_sim.controllers.adaptive.swap_rule import swap_called_off, worth_swapping
from comc_sim.controllers.adaptive.trace import TraceRow, trace_table
from comc_sim.controllers.adaptive.warm import Prior, active_time_s, warm_row
from comc_sim.controllers.base import ControlLoop, Facade, SumoNeeds
from comc_sim.controllers.comc import CoMCController
from comc_sim.controllers.comc.lanes import ENTRY_CLEAR_M, MultiLane
from comc_sim.controllers.comc.replan import hand_back_queue, queue_fits, settle_wait_position, swap_plan
from comc_sim.corridor.adaptive_spec import AdaptiveSpec
from comc_sim.corridor.network import lane_detector_id
from comc_sim.corridor.scenario import CoMCSpec
from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.model import plan_for
from comc_sim.planner.multilane import DEFAULT_COURTESY, plan_lanes
from comc_sim.planner.plan import Plan, Variant

MAIN_LOOP = "adaptive_main"
"""The estimator's mainline loop."""

RAMP_LOOP = "adaptive_ramp"
"""The estimator's ramp loop."""

READ_LAG_S = 0.5
"""A loop interval is read this long after it ends (s), once SUMO has closed it."""


class Mode(Enum):
    """Whether CoMC runs (the plan trace's ``mode`` column)."""

    INACTIVE = "inactive"
    """Uncontrolled merging: nobody is held, no F is appointed."""
    ACTIVE = "active"
    HANDING_BACK = "handing_back"
    """Switched off: running cycles finish, then the ramp queue is released."""


class AdaptiveCoMCController:
    """CoMC with its plan from loop estimates, re-planned on a period, active only where it pays."""

    def __init__(
        self,
        params: PlannerParams,
        seed: int,
        settings: CoMCSpec,
        spec: AdaptiveSpec,
        variant: Variant = "tabulated",
        border_m: float = 100.0,
        demand_vph: Callable[[float, float], tuple[float, float]] | None = None,
        benefit: BenefitMap | None = None,
        main_lanes: int = 1,
        upstream_m: float = 2000.0,
        off_mode: OffMode | None = None,
        prior: Prior | None = None,
    ) -> None:
        """``demand_vph(t0, t1)``: the demanded (main, ramp) flows over [t0, t1), for the trace only.

        They are written to the plan trace beside the estimates and never read by a decision.
        ``benefit``: the activation rule's measured map (by default the built-in table of
        ``main_lanes`` lanes over what merges while CoMC is off: ``off_mode``'s strategy if
        ``spec.compare_with`` is ``off-mode``, else base). ``main_lanes`` > 1: one mainline loop a
        lane, ``ENTRY_CLEAR_M`` after the entry ``upstream_m`` upstream of MP (the one-lane loop's
        ``main_loop_x_m`` is not used).
        ``off_mode``: the per-vehicle strategy that merges while CoMC is off (None: SUMO's merging).
        ``prior``: the demand to start on with (``[adaptive] warm_start``, :mod:`.warm`; None: off).
        """
        self.params, self.seed, self.settings, self.spec = params, seed, settings, spec
        self.variant: Variant = variant
        over = off_mode.strategy.name if off_mode is not None and spec.compare_with == "off-mode" else "base"
        self.benefit = benefit or load_benefit(lanes=main_lanes, against=over)
        self.border_m = border_m
        self.decision_period_s = 0.1
        self.main_lanes = main_lanes
        period = spec.loop_period_s
        main_x = spec.main_loop_x_m if main_lanes == 1 else -upstream_m + ENTRY_CLEAR_M
        self._main_loops = tuple(lane_detector_id(MAIN_LOOP, k, main_lanes) for k in range(main_lanes))
        self.needs = SumoNeeds(
            loops=(
                *(ControlLoop(loop, main_x, period, lane=k) for k, loop in enumerate(self._main_loops)),
                ControlLoop(RAMP_LOOP, spec.ramp_loop_x_m, period, stream="ramp"),
            )
        )
        history = max(spec.plan_window_s, spec.activation_window_s, spec.regime_window_s)
        self.main = LoopEstimator(history)
        """The mainline's loop (on N lanes, the lanes' totals)."""
        self.lanes = [LoopEstimator(history) for _ in range(main_lanes)] if main_lanes > 1 else []
        """On N lanes, each lane's loop (the shares the mainline flow is split by)."""
        self.ramp = LoopEstimator(history)
        self.regimes = (Regime(spec), Regime(spec))
        """The plan's input flows, mainline and ramp (:mod:`.regime`)."""
        self._demand_vph = demand_vph
        self._prior = prior
        """The demand a warm start plans for (None: CoMC starts off)."""
        self._warm = False
        """Whether the warm start switched CoMC on (the trace's first row is then its own)."""
        self._now_s = 0.0
        self.off_mode = off_mode
        self.inherited = InheritedRamp()
        """The ramp vehicles no controller drove at a switch-on: no facilitator until they have merged."""
        self.mode = Mode.INACTIVE
        self.comc: CoMCController | None = None
        self.inputs_vph: tuple[float, float] | None = None
        """Flows the plan in force was made from."""
        self.plan: Plan | None = None
        self.pending: Plan | None = None
        """A new plan waiting for the running cycles to end."""
        self._courtesy_vph: dict[Plan, float] = {}
        """On N lanes, each plan's courtesy flow (the plans are the merge lane's)."""
        self.trace: list[TraceRow] = []
        self.swaps = self.switches = self.handed_back = self.swaps_cancelled = 0
        self.service = RampService(spec.service_backlog_platoons if off_mode is not None else 0.0)
        """When the ramp is handed over to the off mode because CoMC's cycles no longer serve it
        (:mod:`.service`); never to SUMO's own merging, which broke the corridor down."""
        self._next_read_s = math.inf
        self._entries_s: list[float] = []
        """Times of the ramp vehicles entering since the last interval read (``ramp_entry_count``)."""
        self._ramp_waiting = 0
        """Ramp vehicles waiting to enter the network at the last interval read (``ramp_entry_count``)."""
        self._next_decision_s = math.inf
        self._last_plan_change_s = -math.inf
        self._last_switch_s = -math.inf

    def start(self, sim: Facade) -> None:
        """The loops close their first interval one period in."""
        now = sim.time_s()
        self._next_read_s = now + self.spec.loop_period_s + READ_LAG_S
        self._next_decision_s = now + self.spec.replan_period_s + READ_LAG_S
        if self.off_mode is not None:
            self.off_mode.start(sim)
        if self._prior is not None:
            self._warm_start(sim, now, self._prior)

    def step(self, sim: Facade) -> None:
        """Read the loops when an interval has closed, re-plan on the period, run CoMC while it is on."""
        now = self._now_s = sim.time_s()
        if self.spec.ramp_entry_count:
            self._entries_s.extend(now for veh in sim.departed() if sim.stream(veh) == "ramp")
        if now >= self._next_read_s - 1e-9:
            self._read(sim, now)
        if now >= self._next_decision_s - 1e-9:
            self._next_decision_s += self.spec.replan_period_s
            self._decide(sim, now)
        if self.off_mode is not None:
            self.off_mode.step(sim, self.comc, self.mode is Mode.INACTIVE)
        if self.comc is None or self.mode is Mode.INACTIVE:
            return
        settle_wait_position(self.comc)
        comc = self.comc
        if self.pending is not None and swap_called_off(
            self.pending, comc.plan, len(comc.queue.vehicles), ramp_places(comc, sim.geometry().ramp_m)
        ):
            self.pending = None  # waiting for the cycles to end would overfill the ramp: keep the plan
            self.comc.appointing = True
            self.swaps_cancelled += 1
        appointing = self.comc.appointing
        if self.off_mode is not None:  # no facilitator before the off mode's vehicles have merged
            self.comc.appointing = self.off_mode.gate(self.comc)
        self.comc.appointing = self.inherited.gate(sim, self.comc.appointing, self.comc.owns)
        self.comc.step(sim)
        self.comc.appointing = appointing
        if self.comc.idle:
            self._between_cycles(sim, now)

    # ---- estimation and decisions --------------------------------------------------------------
    def _read(self, sim: Facade, now: float) -> None:
        period = self.spec.loop_period_s
        end = self._next_read_s - READ_LAG_S
        self._next_read_s += period
        entered = sum(end - period <= t < end for t in self._entries_s)
        self._entries_s = [t for t in self._entries_s if t >= end]
        waiting, self._ramp_waiting = self._ramp_waiting, sim.waiting_to_enter("ramp")
        arrived = entered + self._ramp_waiting - waiting  # a queue back to the entry delays entries only
        if end <= self.spec.warmup_s + 1e-9:
            return
        lanes = [
            Interval(end, period, sim.loop_vehicles(loop), sim.loop_speed_mps(loop))
            for loop in self._main_loops
        ]
        if self.main_lanes > 1:
            for est, interval in zip(self.lanes, lanes, strict=True):
                est.add(interval)
        self.main.add(lanes[0] if self.main_lanes == 1 else lanes_total(lanes))
        count = sim.loop_vehicles(RAMP_LOOP)
        if self.spec.ramp_entry_count:
            count = arrived  # a queue standing over the loop, or back to the entry, cannot blind it
        self.ramp.add(Interval(end, period, count, sim.loop_speed_mps(RAMP_LOOP)))

    def _decide(self, sim: Facade, now: float) -> None:
        spec = self.spec
        self.service.read(self._ramp_waiting)
        main, ramp = self.main.estimate(spec.plan_window_s), self.ramp.estimate(spec.plan_window_s)
        window = spec.activation_window_s
        wide = spec.dispersion_aware
        main_a, ramp_a = self.main.estimate(window, wide), self.ramp.estimate(window, wide)
        plan_s = spec.plan_window_s
        main_f, ramp_f = self.main.estimate(plan_s, wide), self.ramp.estimate(plan_s, wide)
        if main is None or ramp is None or main_a is None or ramp_a is None:
            return
        assert main_f is not None and ramp_f is not None
        if main.covered_s < spec.min_coverage_s - 1e-9:
            return
        running = self.comc.plan.n if self.comc is not None and self.mode is Mode.ACTIVE else 0
        if running and self.service.hands_over(self._ramp_waiting, running):
            self._switch_off(now)  # at once, whatever the dwell: the cycles no longer serve the ramp
        candidate = self._replan(sim, now)
        z = spec.activation_z
        benefit = self.benefit.at
        low = benefit(main_a.shifted(-z), ramp_a.shifted(-z))
        high = benefit(main_a.shifted(spec.off_z), ramp_a.shifted(spec.off_z))
        zf = spec.fast_on_z
        if benefit(main_f.shifted(-zf), ramp_f.shifted(-zf)) > spec.fast_on_benefit_s:
            low = max(low, spec.fast_on_benefit_s)  # a surge: the plan window alone is convincing
        # an infeasible new plan while CoMC runs keeps the running one (switching off at a demand
        # beyond the plan's reach would leave the merge to break down)
        feasible = (candidate is not None and candidate.feasible) or self.mode is Mode.ACTIVE
        want = feasible and decide(self.mode is Mode.ACTIVE, low, high, spec.on_benefit_s, spec.off_benefit_s)
        on_now = self.mode is Mode.ACTIVE
        want = want and not self.service.hold
        if want != on_now and now - self._last_switch_s >= spec.min_switch_dwell_s - 1e-9:
            if want and self.mode is Mode.INACTIVE and candidate is not None:
                self._switch_on(sim, now, candidate)
            elif not want and on_now:
                self._switch_off(now)
        self.trace.append(self._row(sim, now, main, ramp, main_a, ramp_a, low, high))

    def _replan(self, sim: Facade, now: float) -> Plan | None:
        """The plan for the estimated state, its inputs held by :mod:`.regime`; None before any data."""
        end_s = self._next_read_s - self.spec.loop_period_s - READ_LAG_S  # the last interval's end
        loops = (self.main, self.ramp)
        proposals = [reg.proposal(loop, end_s) for reg, loop in zip(self.regimes, loops, strict=True)]
        dwelt = now - self._last_plan_change_s >= self.spec.min_plan_dwell_s - 1e-9
        if self.plan is not None and (not dwelt or all(p is None for p in proposals)):
            return self.plan
        for reg, proposed in zip(self.regimes, proposals, strict=True):
            if proposed is not None:
                reg.input_vph = proposed
        if self.regimes[0].input_vph is None or self.regimes[1].input_vph is None:
            return self.plan
        self.inputs_vph = (self.regimes[0].input_vph, self.regimes[1].input_vph)
        self._last_plan_change_s = now
        plan = self._plan_that_fits(sim, *self.inputs_vph)
        running = self.comc.plan if self.comc is not None else None
        swap = running is not None and worth_swapping(running, plan, self.params, self.spec.swap_gain)
        if self.mode is Mode.ACTIVE and swap:
            self.pending = plan
            assert self.comc is not None
            self.comc.appointing = False  # the running cycles finish under their plan
        self.plan = plan
        return plan

    def _plan_that_fits(self, sim: Facade, main_vph: float, ramp_vph: float) -> Plan:
        """The planner's optimum whose queue fits the ramp and the corridor (:func:`.room.plan_that_fits`)."""
        geo, decel = sim.geometry(), self.settings.facilitator_decel_mps2
        return plan_that_fits(self._solve, self.params, geo, decel, main_vph, ramp_vph, self.variant)

    def _solve(self, params: PlannerParams, main_vph: float, ramp_vph: float) -> Plan:
        """The planner's optimum: one lane's, or on N lanes the merge lane's (its courtesy flow kept).

        On N lanes the mainline flow is split by the lanes' shares over the plan window (before any
        count, a warm start's prior shares, else equal ones), and courtesy changes are planned unless
        ``[comc] courtesy = false``.
        """
        if self.main_lanes == 1:
            return plan_for(params, main_vph, ramp_vph, self.variant)
        estimates = [lane.estimate(self.spec.plan_window_s) for lane in self.lanes]
        flows = [e.flow_vph if e is not None else 0.0 for e in estimates]
        total = sum(flows)
        prior = list(self._prior.lane_shares) if self._prior is not None else []
        equal = [1.0 / self.main_lanes] * self.main_lanes
        shares = [f / total for f in flows] if total > 0 else prior or equal
        courtesy = DEFAULT_COURTESY if self.settings.courtesy else None
        lane_flows = [main_vph * share for share in shares]
        lane_plan = plan_lanes(params, lane_flows, ramp_vph, self.variant, courtesy)
        self._courtesy_vph[lane_plan.merge] = lane_plan.courtesy_vph if lane_plan.feasible else 0.0
        return lane_plan.merge

    # ---- switching and swapping ------------------------------------------------------------------
    def _warm_start(self, sim: Facade, now: float, prior: Prior) -> None:
        """CoMC on at once with the plan for the prior flows (``[adaptive] warm_start``), if it fits and pays.

        The flows are the inputs of a regime that begins now: the loops replace them after a plan
        window of counts (:meth:`.regime.Regime.proposal`).
        """
        plan = self._plan_that_fits(sim, prior.main_vph, prior.ramp_vph)
        benefit_s = self.benefit.at(prior.main_vph, prior.ramp_vph)
        if not plan.feasible or benefit_s <= self.spec.on_benefit_s:
            return
        for regime, flow in zip(self.regimes, (prior.main_vph, prior.ramp_vph), strict=True):
            regime.input_vph, regime.start_s = flow, now
        self.inputs_vph, self.plan, self._last_plan_change_s = (prior.main_vph, prior.ramp_vph), plan, now
        self._switch_on(sim, now, plan)
        self._warm = True
        self.trace.append(warm_row(now, prior, plan, benefit_s))

    def _switch_on(self, sim: Facade, now: float, plan: Plan) -> None:
        main, ramp = self.main.estimate(self.spec.plan_window_s), self.ramp.estimate(self.spec.plan_window_s)
        if main is not None and ramp is not None and (main.flow_vph, ramp.flow_vph) != self.inputs_vph:
            for regime, est in zip(self.regimes, (main, ramp), strict=True):
                regime.restart(est.flow_vph, now)
            self.inputs_vph = (main.flow_vph, ramp.flow_vph)
            self._last_plan_change_s = now
            fresh = self._plan_that_fits(sim, *self.inputs_vph)
            self.plan = plan = fresh if fresh.feasible else plan
        self.mode = Mode.ACTIVE
        self._last_switch_s = now
        self.switches += 1
        self.pending = None
        if self.comc is None:
            lanes = MultiLane(self.main_lanes, self._courtesy(plan)) if self.main_lanes > 1 else None
            self.comc = CoMCController(
                plan, self.params, self.seed, self.settings, border_m=self.border_m, lanes=lanes
            )
            self.comc.start(sim)
        elif plan != self.comc.plan:
            self.swaps += 1
            swap_plan(self.comc, sim, plan, self.swaps, self._courtesy(plan))
        self.comc.appointing = True
        self.inherited.seize(sim, self.comc.owns)

    def _courtesy(self, plan: Plan) -> float:
        """The courtesy flow planned with ``plan`` (veh/h; 0 on one lane)."""
        return self._courtesy_vph.get(plan, 0.0)

    def _switch_off(self, now: float) -> None:
        self.mode = Mode.HANDING_BACK
        self._last_switch_s = now
        self.switches += 1
        self.pending = None
        if self.comc is not None:
            self.comc.appointing = False

    def _between_cycles(self, sim: Facade, now: float) -> None:
        """No cycle open: finish a hand-back, or swap in a pending plan."""
        assert self.comc is not None
        if self.mode is Mode.HANDING_BACK:
            self.handed_back += hand_back_queue(self.comc, sim)
            if self.comc.lanes is not None:
                self.comc.lanes.pause(sim)  # the mainline's own lane changes are back while CoMC is off
            self.mode = Mode.INACTIVE
            return
        if self.pending is None:
            return
        if not queue_fits(self.comc, sim, self.pending):
            self.handed_back += hand_back_queue(self.comc, sim)
        self.swaps += 1
        swap_plan(self.comc, sim, self.pending, self.swaps, self._courtesy(self.pending))
        self.pending = None
        self.comc.appointing = True

    # ---- results -----------------------------------------------------------------------------------
    def _row(
        self,
        sim: Facade,
        now: float,
        main: Estimate,
        ramp: Estimate,
        main_a: Estimate,
        ramp_a: Estimate,
        low: float,
        high: float,
    ) -> TraceRow:
        demand = (math.nan, math.nan)
        if self._demand_vph is not None:
            demand = self._demand_vph(now - main.covered_s, now)
        running = self.comc.plan if self.comc is not None and self.mode is not Mode.INACTIVE else None
        queued = places = math.nan
        if self.comc is not None:
            queued = len(self.comc.queue.vehicles)
            places = ramp_places(self.comc, sim.geometry().ramp_m)
        return TraceRow(
            now, main, ramp, main_a, ramp_a, demand, self.inputs_vph, self.plan, running, low, high,
            self.mode.value, self.pending is not None, queued, places,
        )  # fmt: skip

    def tables(self) -> dict[str, pd.DataFrame]:
        """The plan trace, and the CoMC controller's ``cycles`` and ``ramp_delays`` once it ran."""
        out = {"plan_trace": trace_table(self.trace)}
        if self.comc is not None:
            out.update(self.comc.tables())
        if self.off_mode is not None:
            out.update(self.off_mode.tables())
        return out

    def summary(self) -> dict[str, object]:
        """CoMC's figures (once it ran) and the adaptive controller's own."""
        out: dict[str, object] = dict(self.comc.summary()) if self.comc is not None else {}
        out.update(self.off_mode.summary() if self.off_mode is not None else {"off_mode": "base"})
        active_s = active_time_s(self.trace, self.spec.replan_period_s, self._now_s, self._warm)
        out.update(
            controller="comc",
            adaptive=True,
            comc_active=bool(active_s),
            adaptive_active_s=active_s,
            adaptive_switches=self.switches,
            adaptive_plan_swaps=self.swaps,
            adaptive_swaps_cancelled=self.swaps_cancelled,
            adaptive_handed_back=self.handed_back,
            adaptive_service_switch_offs=self.service.switch_offs,
            **self.inherited.summary(),
        )
        return out
