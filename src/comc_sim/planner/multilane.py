"""The planner on a freeway with N mainline lanes: the single-lane model plus courtesy lane changes.

Lane 0 is the rightmost lane, the one the acceleration lane joins; the model of Sections II-III
applies to its flow. Upstream of the speed-change position SC the planner may ask a flow c (veh/s)
of lane-0 vehicles to move one lane left, to lane 1 ("courtesy lane changes"), and picks c with
n, v_C and d:

    minimise  D(c) = D_1(q_0 - c, lambda) + w_m * c * cost_s * 3600     (veh s / h)
    over      0 <= c <= c_max = min(q_0 - floor, max(0, lane_cap_share * C - q_1)),

where D_1 is the single-lane optimum of :func:`.model.solve` and C the capacity of the fundamental
diagram (26) at v_O. Pure maths, no SUMO.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from comc_sim.config import ConfigError, check_fields
from comc_sim.planner.inputs import SECONDS_PER_HOUR, PlannerParams, mps_to_kmh
from comc_sim.planner.model import Model, diagram_for, solve
from comc_sim.planner.plan import Plan, Variant

__all__ = [
    "DEFAULT_COURTESY",
    "CourtesySearch",
    "CourtesySpec",
    "LanePlan",
    "LaneProblem",
    "check_lane_flows",
    "lane_problem",
    "plan_lanes",
    "split_flow",
]

MAX_LANES = 4
"""Most mainline lanes the planner takes (lane 0, the merge lane, and up to three to its left)."""

MERGE_LANE_FLOOR_VPH = 1.0
"""Smallest lane-0 flow courtesy may leave (veh/h): state O needs q_O > 0 (h_O = 1 / q_O)."""

COARSE_POINTS = 17
"""Courtesy flows of the coarse grid over [0, c_max], both ends included."""

SEARCH_TOL_VPH = 0.1
"""Width of bracket at which the search over c stops (veh/h)."""

INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0
"""1 / golden ratio: the share of the bracket kept by each golden-section step."""


@dataclass(frozen=True)
class CourtesySpec:
    """How far the planner may use courtesy lane changes from lane 0 to lane 1, and what one costs."""

    lane_cap_share: float = field(default=0.72, metadata={"range": (0.0, 1.0), "open": "lo"})
    """Lane 1 may be loaded to at most this share of the diagram's capacity at v_O (eq. 26).

    0.72 x 3345 veh/h is about 2400 veh/h/lane, the HCM basic-freeway-segment capacity at a
    120 km/h free-flow speed, so that the left lane keeps a margin from breakdown: W99's diagram
    with CC1 = 0.9 s is an ideal CAV stream's capacity, not what a lane with inserting vehicles holds.
    """
    cost_s: float | None = field(default=None, metadata={"range": (0.0, 60.0), "open": "lo", "unit": "s"})
    """Total delay one courtesy change costs, the mover and its new followers in lane 1 (s).

    None means one minimum headway at v_O (``fd.headway_s(v_o)``, about 1.08 s): the inserted
    vehicle takes at most one minimum headway from the stream behind it.
    """

    def __post_init__(self) -> None:
        check_fields(self, "courtesy")

    def cost_for(self, params: PlannerParams) -> float:
        """The cost of one courtesy change (s), resolving None to one minimum headway at v_O."""
        if self.cost_s is not None:
            return self.cost_s
        return float(diagram_for(params).headway_s(params.v_o))


DEFAULT_COURTESY = CourtesySpec()
"""The courtesy rule with its documented defaults (share 0.72, cost one minimum headway)."""


@dataclass(frozen=True)
class LanePlan:
    """A multi-lane plan: the merge lane's CoMC plan, the courtesy flow and the lane flows (veh/h)."""

    merge: Plan
    """The CoMC plan of lane 0 at its flow after the courtesy moves (the single-lane type)."""
    n_lanes: int
    lane_flows_vph: tuple[float, ...]
    """Flows arriving at the courtesy zone, lane 0 (the merge lane) first."""
    courtesy_vph: float
    """Flow c moved from lane 0 to lane 1 upstream of SC."""
    courtesy_bound_vph: float
    """c_max: the most courtesy allowed (0 with one lane or courtesy disabled)."""
    bound_by: str
    """What sets c_max: "lane 1 share of capacity", "merge-lane flow", "one lane" or "disabled"."""
    lane_flows_after_vph: tuple[float, ...]
    """Lane flows after the moves; lane 0's is the state O flow of :attr:`merge`."""
    courtesy_cost_s: float
    """Delay of one courtesy change (s)."""
    courtesy_delay_veh_s_per_h: float
    """w_m c cost_s, in veh s / h."""
    delay_veh_s_per_h: float
    """D(c): the merge lane's D of eq. (1) plus the courtesy delay (NaN if infeasible)."""
    reason: str = ""
    """Why no plan is feasible (empty if one is)."""

    @property
    def feasible(self) -> bool:
        """Whether the merge lane has a feasible CoMC plan at the chosen courtesy flow."""
        return self.merge.feasible

    def as_json(self) -> dict[str, object]:
        """JSON-ready data, the merge lane's plan nested as :meth:`Plan.as_json` gives it.

        As there, an infeasible plan leaves out the quantities it does not have.
        """
        out: dict[str, object] = {
            "feasible": self.feasible,
            "reason": self.reason,
            "n_lanes": self.n_lanes,
            "lane_flows_vph": list(self.lane_flows_vph),
            "ramp_vph": self.merge.ramp_vph,
            "courtesy_bound_vph": self.courtesy_bound_vph,
            "bound_by": self.bound_by,
            "courtesy_cost_s": self.courtesy_cost_s,
        }
        if self.feasible:
            out.update(
                courtesy_vph=self.courtesy_vph,
                lane_flows_after_vph=list(self.lane_flows_after_vph),
                courtesy_delay_veh_s_per_h=self.courtesy_delay_veh_s_per_h,
                delay_veh_s_per_h=self.delay_veh_s_per_h,
            )
        out["merge_lane"] = self.merge.as_json()
        return out


@dataclass(frozen=True)
class LaneProblem:
    """One multi-lane planning problem, validated, in SI units: the flows, the bound on c, its cost."""

    params: PlannerParams
    lane_flows: tuple[float, ...]
    """Lane flows (veh/s), lane 0 first."""
    lam: float
    """Ramp arrival rate lambda (veh/s)."""
    variant: Variant
    c_max: float
    """Largest courtesy flow (veh/s)."""
    bound_by: str
    cost_s: float
    """Delay of one courtesy change (s)."""

    def model(self, c: float) -> Model:
        """The single-lane model of lane 0 after a courtesy flow c (veh/s) has left it."""
        return Model(self.params, self.lane_flows[0] - c, self.lam, self.variant)

    def courtesy_delay(self, c: float) -> float:
        """w_m c cost_s: what the moves cost the mover and lane 1 (veh s / h).

        The other lanes pay nothing else: c <= c_max keeps lane 1 below lane_cap_share x C, where
        the diagram (26) serves any flow at v_O, and lanes 2 and up are untouched.
        """
        return self.params.w_m * c * self.cost_s * SECONDS_PER_HOUR

    def objective(self, c: float) -> tuple[float, Plan]:
        """D(c) = D_1(q_0 - c, lambda) + courtesy delay, with the merge-lane plan; inf if infeasible.

        Infeasible too where the merge lane would carry fewer vehicles than the plan has cycles:
        every cycle needs a merge-lane vehicle to be F, which the single-lane model takes for granted.
        """
        plan = solve(self.model(c))
        if not plan.feasible or (self.lane_flows[0] - c) * SECONDS_PER_HOUR < plan.cycles_per_hour:
            return math.inf, plan
        return plan.delay_veh_s_per_h + self.courtesy_delay(c), plan

    def result(self, c: float, plan: Plan) -> LanePlan:
        """The multi-lane plan for courtesy flow c (veh/s) with ``plan`` as the merge lane's plan."""
        after = list(self.lane_flows)
        if c > 0:
            after[0] -= c
            after[1] += c
        feasible = plan.feasible
        return LanePlan(
            merge=plan,
            n_lanes=len(self.lane_flows),
            lane_flows_vph=_vph(self.lane_flows),
            courtesy_vph=c * SECONDS_PER_HOUR,
            courtesy_bound_vph=self.c_max * SECONDS_PER_HOUR,
            bound_by=self.bound_by,
            lane_flows_after_vph=_vph(after),
            courtesy_cost_s=self.cost_s,
            courtesy_delay_veh_s_per_h=self.courtesy_delay(c),
            delay_veh_s_per_h=plan.delay_veh_s_per_h + self.courtesy_delay(c) if feasible else math.nan,
            reason="" if feasible else plan.reason,
        )

    def infeasible(self) -> LanePlan:
        """No c in [0, c_max] gives a feasible merge-lane plan: say so, with the plan at c = 0."""
        at_zero = self.result(0.0, solve(self.model(0.0)))
        if self.c_max <= 0:
            return at_zero
        at_bound = solve(self.model(self.c_max))
        reason = (
            f"no courtesy flow up to c_max = {self.c_max * SECONDS_PER_HOUR:.0f} veh/h ({self.bound_by}) "
            f"gives a feasible merge-lane plan; at c_max, lane 0 carries "
            f"{at_bound.main_vph:.0f} veh/h and {at_bound.reason}"
        )
        return dataclasses.replace(at_zero, reason=reason)


def _vph(flows_vps: Sequence[float]) -> tuple[float, ...]:
    return tuple(q * SECONDS_PER_HOUR for q in flows_vps)


def split_flow(total_vph: float, n_lanes: int) -> tuple[float, ...]:
    """A total mainline flow split equally over ``n_lanes`` lanes (veh/h each)."""
    if not 1 <= n_lanes <= MAX_LANES:
        raise ConfigError(f"number of lanes {n_lanes} is out of range; allowed 1-{MAX_LANES}")
    return (total_vph / n_lanes,) * n_lanes


def check_lane_flows(
    params: PlannerParams, lane_flows_vph: Sequence[float], where: str = "lane flows"
) -> None:
    """1 to :data:`MAX_LANES` lanes, each flow finite and below capacity at v_O, lane 0's positive.

    ``where`` starts every message (the command line passes the option that gave the flows).
    """
    if not 1 <= len(lane_flows_vph) <= MAX_LANES:
        raise ConfigError(f"{where}: {len(lane_flows_vph)} lanes; allowed 1-{MAX_LANES}")
    capacity_vph = diagram_for(params).capacity_vps(params.v_o) * SECONDS_PER_HOUR
    for lane, flow_vph in enumerate(lane_flows_vph):
        low_ok = flow_vph > 0 if lane == 0 else flow_vph >= 0
        if not (math.isfinite(flow_vph) and low_ok and flow_vph < capacity_vph):
            left, note = ("(", "; lane 0, the merge lane, needs a flow") if lane == 0 else ("[", "")
            raise ConfigError(
                f"{where}: lane {lane} = {flow_vph:g} veh/h is out of range; allowed {left}0, "
                f"{capacity_vph:.0f}) veh/h (below the fundamental diagram's capacity at v_O = "
                f"{mps_to_kmh(params.v_o):.0f} km/h{note})"
            )


def lane_problem(
    params: PlannerParams,
    lane_flows_vph: Sequence[float],
    ramp_vph: float,
    variant: Variant,
    courtesy: CourtesySpec | None,
) -> LaneProblem:
    """Validate the lane flows and work out c_max; ``courtesy=None`` disables courtesy (c = 0)."""
    check_lane_flows(params, lane_flows_vph)
    capacity = diagram_for(params).capacity_vps(params.v_o)
    flows = tuple(q / SECONDS_PER_HOUR for q in lane_flows_vph)
    c_max, bound_by = 0.0, "one lane" if len(flows) == 1 else "disabled"
    if len(flows) > 1 and courtesy is not None:
        movable = max(0.0, flows[0] - MERGE_LANE_FLOOR_VPH / SECONDS_PER_HOUR)
        room = max(0.0, courtesy.lane_cap_share * capacity - flows[1])
        c_max = min(movable, room)
        bound_by = "lane 1 share of capacity" if room <= movable else "merge-lane flow"
    cost = courtesy.cost_for(params) if courtesy is not None else 0.0
    return LaneProblem(params, flows, ramp_vph / SECONDS_PER_HOUR, variant, c_max, bound_by, cost)


@dataclass
class CourtesySearch:
    """The search over c for one problem: every value it computes is kept if it is the best so far."""

    problem: LaneProblem
    best: tuple[float, float, Plan] | None = None
    """(D, c, merge-lane plan) of the best c evaluated."""

    def evaluate(self, c: float) -> tuple[float, int]:
        """D(c) and the merge lane's n at c (inf and 0 where infeasible)."""
        value, plan = self.problem.objective(c)
        if self.best is None or value < self.best[0]:
            self.best = (value, c, plan)
        return value, plan.n

    def piece_edge(self, inside: float, outside: float, n: int) -> float:
        """Where the platoon size stops being n between ``inside`` (n) and ``outside`` (not n), by bisection.

        Returns the last c with n; the values just beyond the edge, where D jumps, are evaluated too.
        """
        while abs(inside - outside) > SEARCH_TOL_VPH / SECONDS_PER_HOUR:
            mid = 0.5 * (inside + outside)
            if self.evaluate(mid)[1] == n:
                inside = mid
            else:
                outside = mid
        return inside

    def golden_section(self, lo: float, hi: float) -> None:
        """Shrink [lo, hi] around a minimum of D until it is narrower than :data:`SEARCH_TOL_VPH`."""
        x1, x2 = hi - INV_PHI * (hi - lo), lo + INV_PHI * (hi - lo)
        f1, f2 = self.evaluate(x1)[0], self.evaluate(x2)[0]
        while hi - lo > SEARCH_TOL_VPH / SECONDS_PER_HOUR:
            if f1 <= f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - INV_PHI * (hi - lo)
                f1 = self.evaluate(x1)[0]
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + INV_PHI * (hi - lo)
                f2 = self.evaluate(x2)[0]

    def run(self) -> None:
        """A coarse grid over [0, c_max], then the edges of the best point's n and golden section.

        D(c) is smooth while n stays the same and jumps down where a smaller n becomes feasible, so
        the optimum is inside one n's stretch or just past a jump: the grid finds the stretch, the
        bisections its edges (and the values just past them), the golden section its inside.
        """
        c_max = self.problem.c_max
        if c_max <= 0:
            self.evaluate(0.0)
            return
        grid = [float(c) for c in np.linspace(0.0, c_max, COARSE_POINTS)]
        values, sizes = zip(*(self.evaluate(c) for c in grid), strict=True)
        i, last = int(np.argmin(values)), len(grid) - 1
        if not math.isfinite(values[i]):
            return
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, last)]
        if i > 0 and sizes[i - 1] != sizes[i]:
            lo = self.piece_edge(grid[i], grid[i - 1], sizes[i])
        if i < last and sizes[i + 1] != sizes[i]:
            hi = self.piece_edge(grid[i], grid[i + 1], sizes[i])
        self.golden_section(lo, hi)


def plan_lanes(
    params: PlannerParams,
    lane_flows_vph: Sequence[float],
    ramp_vph: float,
    variant: Variant = "tabulated",
    courtesy: CourtesySpec | None = DEFAULT_COURTESY,
) -> LanePlan:
    """The best courtesy flow c and the merge lane's CoMC plan for N lanes (veh/h in and out).

    The search is :meth:`CourtesySearch.run`. Courtesy can turn an infeasible demand into a
    feasible one; if no c does, the result is infeasible with a reason. With one lane, or
    ``courtesy=None``, c = 0 and the merge plan is :func:`.model.plan_for`'s.
    """
    problem = lane_problem(params, lane_flows_vph, ramp_vph, variant, courtesy)
    search = CourtesySearch(problem)
    search.run()
    assert search.best is not None  # run() evaluates at least one c
    value, c, plan = search.best
    if not math.isfinite(value):
        return problem.infeasible()
    return problem.result(c, plan)
