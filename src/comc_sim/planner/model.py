"""The analytical CoMC planner of Sections II-B and III: pick n, v_C and d minimising total delay D.

Pure maths, no SUMO. Symbols follow the paper (``v_c``, ``h_o``, ``omega``...) and every function
cites its equation. Two readings of the gap constraint a are offered:

- ``tabulated`` (default): d/v_C - d/v_O >= n h_C, a gap of n platoon headways plus the original
  headway h_O. This reading reproduces the paper's Table IV.
- ``printed``: eqs. (23)-(24) as printed, h_O + d/v_C - d/v_O >= (n + 1) h_C.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from comc_sim.config import ConfigError
from comc_sim.planner.fundamental import FundamentalDiagram, W99Diagram
from comc_sim.planner.inputs import SECONDS_PER_HOUR, PlannerParams, check_params, mps_to_kmh
from comc_sim.planner.plan import STORAGE_BINDING, VARIANTS, Plan, Variant

__all__ = ["VARIANTS", "Model", "Plan", "Variant", "plan_for", "solve"]

FloatArray = NDArray[np.float64]
Num = float | FloatArray
"""A float or an array of floats: the model's formulas work elementwise on both."""

SPEED_GRID_POINTS = 50
"""Speeds scanned between v_crit and v_O when locating the breakpoints (refined by root finding)."""

V_TOP_MARGIN = 1e-6
"""Relative margin below v_O for the top of the v_C search (constraint e: v_C < v_O)."""


def diagram_for(params: PlannerParams) -> W99Diagram:
    """The Wiedemann 99 fundamental diagram of eq. (26) for these parameters."""
    return W99Diagram(cc0_m=params.cc0, cc1_s=params.cc1, length_m=params.length)


@dataclass(frozen=True)
class Model:
    """The CoMC delay model for one traffic state: mainline flow q_O at speed v_O, ramp rate lambda.

    Methods take floats or arrays (broadcast together) and return the same: floats stay floats.
    """

    params: PlannerParams
    q_o: float
    """Mainline flow in state O (veh/s)."""
    lam: float
    """Ramp arrival rate lambda (veh/s)."""
    variant: Variant = "tabulated"
    fd: FundamentalDiagram = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.fd is None:
            object.__setattr__(self, "fd", diagram_for(self.params))
        check_params(self.params)
        capacity = self.fd.capacity_vps(self.params.v_o)
        if not (self.q_o > 0 and math.isfinite(self.q_o)):
            raise ConfigError(
                f"mainline flow must be positive, got {self.q_o * SECONDS_PER_HOUR:g} veh/h; "
                f"allowed (0, {capacity * SECONDS_PER_HOUR:.0f}) veh/h"
            )
        if not (self.lam > 0 and math.isfinite(self.lam)):
            raise ConfigError(
                f"ramp flow must be positive, got {self.lam * SECONDS_PER_HOUR:g} veh/h; allowed > 0 veh/h"
            )
        if self.q_o >= capacity:
            raise ConfigError(
                f"mainline flow {self.q_o * SECONDS_PER_HOUR:.0f} veh/h is at or above the fundamental "
                f"diagram's capacity {capacity * SECONDS_PER_HOUR:.0f} veh/h at v_O = "
                f"{mps_to_kmh(self.params.v_o):.0f} km/h; "
                f"allowed (0, {capacity * SECONDS_PER_HOUR:.0f}) veh/h"
            )
        if self.variant not in VARIANTS:
            raise ConfigError(f"variant {self.variant!r} unknown; allowed: {', '.join(VARIANTS)}")

    # ---- state O and state C -------------------------------------------------------------------
    @property
    def v_o(self) -> float:
        """Speed in state O (m/s)."""
        return self.params.v_o

    @property
    def h_o(self) -> float:
        """Headway in state O, 1 / q_O (s)."""
        return 1.0 / self.q_o

    @property
    def k_o(self) -> float:
        """Density in state O, q_O / v_O (veh/m)."""
        return self.q_o / self.params.v_o

    def h_c(self, v_c: Num) -> Num:
        """Headway in state C from the fundamental diagram (26) (s)."""
        return self.fd.headway_s(v_c)

    def omega(self, v_c: Num) -> Num:
        """Shockwave speed between states O and C, eq. (4) (m/s)."""
        return (self.fd.flow_vps(v_c) - self.q_o) / (self.fd.density_vpm(v_c) - self.k_o)

    def t_sw(self, d: Num, v_c: Num) -> Num:
        """Dissipation time of the shockwave, eq. (8) (s)."""
        return (d + self.params.d_prime) / self.omega(v_c)

    def m_relaxed(self, d: Num, v_c: Num) -> Num:
        """Number of cooperative vehicles, eq. (10) without the ceiling."""
        return (d + self.params.d_prime) / self.h_o * (1.0 / self.omega(v_c) - 1.0 / self.v_o)

    def m_exact(self, d: Num, v_c: Num) -> Num:
        """Number of cooperative vehicles, eq. (10) (whole numbers, as floats)."""
        return np.ceil(self.m_relaxed(d, v_c) - 1e-9)

    # ---- per-vehicle delays, eqs. (2)-(20), one cycle at a time ----------------------------------
    def main_delays(self, d: float, v_c: float, m: int) -> FloatArray:
        """Delay of each of m cooperative vehicles, eqs. (3), (5)-(7) (s)."""
        omega = float(self.omega(v_c))
        i = np.arange(1, m + 1, dtype=np.float64)
        t_o = (i - 1) * omega * self.h_o / (self.v_o - omega)  # eq. (5)
        t_c = (d + self.params.d_prime - self.v_o * t_o) / v_c  # eq. (6)
        t_main0 = (d + self.params.d_prime) / self.v_o  # eq. (3)
        return t_o + t_c - t_main0  # eq. (7)

    def ramp_delays(self, n: int, d: float, v_c: float) -> FloatArray:
        """Delay of each platoon member, eqs. (11)-(20) (s).

        Eq. (20) as printed subtracts t_main^0; eq. (11) and the closed form (27) subtract t_ramp^0
        of eq. (19), which is what is used here.
        """
        p = self.params
        t_br = p.v_r / p.b  # eq. (12)
        s_br = p.v_r**2 / (2 * p.b)  # eq. (13)
        j = np.arange(1, n + 1, dtype=np.float64)
        t_wt = (n - j) / self.lam  # eq. (14)
        t_acc = d / v_c - n * float(self.h_c(v_c))  # eq. (15)
        s = v_c * t_acc / 2  # eq. (17)
        t_cr = p.d_prime / v_c  # eq. (18)
        t_ramp0 = (s_br + s) / p.v_r + p.d_prime / p.v_o  # eq. (19)
        return t_br + t_wt + t_acc + t_cr - t_ramp0

    # ---- closed forms, eqs. (21)-(22), (27)-(28) ---------------------------------------------------
    def cycles_per_hour(self, n: Num) -> Num:
        """Frequency of merging cycles r = 3600 lambda / n, eqs. (21)-(22) (1/h)."""
        return SECONDS_PER_HOUR * self.lam / n

    def sum_main_delay(self, d: Num, v_c: Num, m: Num) -> Num:
        """Eq. (27), mainline part: total delay of m cooperative vehicles in one cycle (veh s)."""
        omega = self.omega(v_c)
        wave = (m - 1) * omega * self.h_o / (2 * (self.v_o - omega))
        return m * (self.v_o - v_c) / v_c * ((d + self.params.d_prime) / self.v_o - wave)

    def sum_ramp_delay(self, n: Num, d: Num, v_c: Num) -> Num:
        """Eq. (27), ramp part: total delay of the n platoon members in one cycle (veh s)."""
        p = self.params
        h_c = self.h_c(v_c)
        return n * (
            p.v_r / (2 * p.b)
            + (d + p.d_prime) / v_c
            - n * h_c
            - (d - n * h_c * v_c) / (2 * p.v_r)
            - p.d_prime / p.v_o
            + (n - 1) / (2 * self.lam)
        )

    def objective(self, n: Num, d: Num, v_c: Num, exact_m: bool = False) -> Num:
        """Objective (1): weighted total delay per hour (veh s / h); m relaxed unless ``exact_m``."""
        m = self.m_exact(d, v_c) if exact_m else self.m_relaxed(d, v_c)
        main = self.params.w_m * self.sum_main_delay(d, v_c, m)
        ramp = self.params.w_r * self.sum_ramp_delay(n, d, v_c)
        return (main + ramp) * self.cycles_per_hour(n)

    def quadratic(self, n: Num, v_c: Num) -> tuple[Num, Num, Num]:
        """Coefficients (A, B, C) of D(d) = A d^2 + B d + C with m relaxed: eq. (28), with weights."""
        p = self.params
        omega = self.omega(v_c)
        h_c = self.h_c(v_c)
        r = self.cycles_per_hour(n)
        beta = (self.v_o - v_c) / v_c
        kappa = (self.v_o - omega) / (self.h_o * omega * self.v_o)  # m = kappa (d + d')
        gamma = omega * self.h_o / (2 * (self.v_o - omega))
        main_a = beta * kappa / (2 * self.v_o)
        main_b = beta * kappa * (p.d_prime / self.v_o + gamma)
        main_c = beta * kappa * (p.d_prime**2 / (2 * self.v_o) + gamma * p.d_prime)
        ramp_b = n * (1 / v_c - 1 / (2 * p.v_r))
        ramp_c = n * (
            p.v_r / (2 * p.b)
            + p.d_prime / v_c
            - n * h_c
            + n * h_c * v_c / (2 * p.v_r)
            - p.d_prime / p.v_o
            + (n - 1) / (2 * self.lam)
        )
        return (
            r * p.w_m * main_a,
            r * (p.w_m * main_b + p.w_r * ramp_b),
            r * (p.w_m * main_c + p.w_r * ramp_c),
        )

    # ---- constraints, eqs. (23)-(25), (29)-(30) ---------------------------------------------------
    def g_create(self, d: Num, v_c: Num) -> Num:
        """Created gap at MP, eq. (23) (s)."""
        return self.h_o + d / v_c - d / self.v_o

    def g_require(self, n: Num, v_c: Num) -> Num:
        """Gap the platoon needs: eq. (24) if ``printed``, n h_C + h_O if ``tabulated`` (s)."""
        h_c = self.h_c(v_c)
        return (n + 1) * h_c if self.variant == "printed" else n * h_c + self.h_o

    def d_gap_bound(self, n: Num, v_c: Num) -> Num:
        """Smallest d meeting constraint a, G_create >= G_require (first line of eq. (29)) (m)."""
        return self.v_o * v_c / (self.v_o - v_c) * (self.g_require(n, v_c) - self.h_o)

    def d_accel_bound(self, n: Num, v_c: Num) -> Num:
        """Smallest d meeting constraint d, a <= a_max (second line of eq. (29)) (m)."""
        return v_c**2 / self.params.a_max + n * self.h_c(v_c) * v_c

    def queue_room_m(self, n: Num) -> Num:
        """Ramp length the queue of constraint f needs upstream of WP: 2 n standstill spacings plus S_BR (m).

        The platoon's n, and the n that arrive on average during one cycle I = n / lambda (eq. 21)
        while it waits and is released, each L + CC0; behind them a vehicle entering the ramp at v_R
        must still stop at b, in S_BR (eq. 13).
        """
        p = self.params
        return 2 * n * p.standstill_spacing_m + p.v_r**2 / (2 * p.b)

    def d_storage_bound(self, n: Num, v_c: Num) -> Num:
        """Largest d meeting constraint f, the ramp's storage: S + :meth:`queue_room_m` <= the ramp (m).

        S = v_C t_ACC / 2 with t_ACC = d / v_C - n h_C (eqs. 15, 17), so S <= R - room is
        d <= 2 (R - room) + n h_C v_C. Infinite without a ramp length (``params.ramp_m`` None).
        """
        ramp_m = self.params.ramp_m
        if ramp_m is None:
            return 0.0 * n * v_c + math.inf
        return 2 * (ramp_m - self.queue_room_m(n)) + n * self.h_c(v_c) * v_c

    def d_bounds(self, n: Num, v_c: Num) -> tuple[Num, Num]:
        """Feasible range [d_lb, d_ub] of eq. (29); d_ub from constraints b and f (-inf where omega <= 0)."""
        lb = np.maximum(np.maximum(self.d_gap_bound(n, v_c), self.d_accel_bound(n, v_c)), 0.0)
        omega = self.omega(v_c)
        with np.errstate(invalid="ignore"):
            ub = np.where(omega > 0, n * omega / self.lam - self.params.d_prime, -np.inf)
        if self.params.ramp_m is not None:
            ub = np.minimum(ub, self.d_storage_bound(n, v_c))
        return lb, ub

    def feasibility_margin(self, n: Num, v_c: Num) -> Num:
        """d_ub - d_lb of eq. (29): (n, v_C) is feasible where this is >= 0 (m)."""
        lb, ub = self.d_bounds(n, v_c)
        return ub - lb

    def d_opt(self, n: Num, v_c: Num) -> Num:
        """Optimal d for (n, v_C), eq. (30); NaN where the range of eq. (29) is empty."""
        lb, ub = self.d_bounds(n, v_c)
        a, b, _c = self.quadratic(n, v_c)
        d = np.minimum(np.maximum(-b / (2 * a), lb), ub)
        return np.where(lb <= ub, d, np.nan)

    def d_opt_objective(self, n: Num, v_c: Num) -> Num:
        """D_opt | (n, v_C): the objective at d_opt, +inf where infeasible."""
        d = self.d_opt(n, v_c)
        value = self.objective(n, np.where(np.isnan(d), 0.0, d), v_c)
        return np.where(np.isnan(d), np.inf, value)

    def n_range(self) -> FloatArray:
        """The platoon sizes searched, 1 .. max_platoon_size, as a column for broadcasting."""
        return np.arange(1, self.params.max_platoon_size + 1, dtype=np.float64)[:, None]

    def best_over_n(self, v_c: Num) -> tuple[NDArray[np.int64], FloatArray]:
        """(n_opt | v_C, D_opt | v_C) of eq. (31) for each speed; n = 0 and D = inf where infeasible."""
        speeds = np.atleast_1d(v_c)[None, :]
        values = np.asarray(self.d_opt_objective(self.n_range(), speeds))
        best = np.argmin(values, axis=0)
        d_best = values[best, np.arange(speeds.shape[1])]
        n_best = np.where(np.isfinite(d_best), best + 1, 0).astype(np.int64)
        return n_best, d_best

    def speed_range(self) -> tuple[float, float]:
        """The search range of v_C: [v_crit, v_O) (constraints c and e)."""
        return self.params.v_crit, self.v_o * (1 - V_TOP_MARGIN)


BINDING_TOLERANCE = 1e-4
"""Relative slack under which a constraint is reported as binding (breakpoints are found to ~3e-6)."""


def make_plan(model: Model, n: int, d: float, v_c: float) -> Plan:
    """Assemble the full plan for a chosen (n, d, v_C), with every derived quantity."""
    p = model.params
    h_c = float(model.h_c(v_c))
    t_acc = d / v_c - n * h_c  # eq. (15)
    a = v_c / t_acc  # eq. (16)
    cycle = n / model.lam  # eq. (21)
    t_sw = float(model.t_sw(d, v_c))  # eq. (8)
    g_create = float(model.g_create(d, v_c))
    g_require = float(model.g_require(n, v_c))
    binding = []
    if abs(g_create - g_require) <= BINDING_TOLERANCE * g_require:
        binding.append("a: gap")
    if abs(cycle - t_sw) <= BINDING_TOLERANCE * cycle:
        binding.append("b: shockwave")
    if abs(v_c - p.v_crit) <= BINDING_TOLERANCE * p.v_crit:
        binding.append("c: v_crit")
    if abs(a - p.a_max) <= BINDING_TOLERANCE * p.a_max:
        binding.append("d: a_max")
    storage_m = float(model.d_storage_bound(n, v_c))
    if math.isfinite(storage_m) and abs(d - storage_m) <= BINDING_TOLERANCE * d:
        binding.append(STORAGE_BINDING)
    m_rel = float(model.m_relaxed(d, v_c))
    return Plan(
        feasible=True,
        reason="",
        variant=model.variant,
        main_vph=model.q_o * SECONDS_PER_HOUR,
        ramp_vph=model.lam * SECONDS_PER_HOUR,
        n=n,
        v_c_mps=v_c,
        d_m=d,
        h_c_s=h_c,
        q_c_vph=float(model.fd.flow_vps(v_c)) * SECONDS_PER_HOUR,
        k_c_vpkm=float(model.fd.density_vpm(v_c)) * 1000.0,
        h_o_s=model.h_o,
        omega_mps=float(model.omega(v_c)),
        m=int(model.m_exact(d, v_c)),
        m_relaxed=m_rel,
        t_sw_s=t_sw,
        cycle_s=cycle,
        cycles_per_hour=float(model.cycles_per_hour(n)),
        t_acc_s=t_acc,
        a_mps2=a,
        wait_position_m=v_c * t_acc / 2,  # eq. (17)
        braking_distance_m=p.v_r**2 / (2 * p.b),  # eq. (13)
        queue_places=p.queue_places(v_c * t_acc / 2),
        g_create_s=g_create,
        g_require_s=g_require,
        sum_main_delay_veh_s=float(model.sum_main_delay(d, v_c, m_rel)),
        sum_ramp_delay_veh_s=float(model.sum_ramp_delay(n, d, v_c)),
        delay_veh_s_per_h=float(model.objective(n, d, v_c)),
        delay_exact_m_veh_s_per_h=float(model.objective(n, d, v_c, exact_m=True)),
        binding=tuple(binding),
    )


def infeasible_plan(model: Model, reason: str) -> Plan:
    """A plan that says why no coordination is possible."""
    return Plan(
        feasible=False,
        reason=reason,
        variant=model.variant,
        main_vph=model.q_o * SECONDS_PER_HOUR,
        ramp_vph=model.lam * SECONDS_PER_HOUR,
    )


REFINE_ROUNDS = 2
"""Rounds of bracket subdivision when refining breakpoints."""

REFINE_POINTS = 120
"""Sub-intervals per bracket and round: the bracket shrinks 120-fold each round."""


def _refine_breakpoints(model: Model, n: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Largest feasible speeds in brackets [lo, hi] (lo feasible, hi not), by repeated subdivision.

    All brackets are refined at once (one array evaluation per round); two rounds of 120 shrink the
    grid's 0.26 m/s bracket to 2e-5 m/s (about 3 mm of d). The feasible end is returned, so the
    plan is feasible.
    """
    t = np.linspace(0.0, 1.0, REFINE_POINTS + 1)[None, :]
    rows = np.arange(len(n))
    for _ in range(REFINE_ROUNDS):
        grid = lo[:, None] + (hi - lo)[:, None] * t
        ok = np.asarray(model.feasibility_margin(n[:, None], grid) >= 0)
        ok[:, 0] = True  # the bracket's low end is feasible by construction
        ok[:, -1] = False
        first_bad = np.argmin(ok, axis=1)
        lo, hi = grid[rows, first_bad - 1], grid[rows, first_bad]
    return lo


def breakpoints(model: Model) -> tuple[FloatArray, FloatArray]:
    """All (n, v_C) at the right end of a speed interval where n is feasible (breakpoints of Fig. 5).

    A feasible interval that reaches the top of the speed range ends there instead.
    """
    v_lo, v_hi = model.speed_range()
    speeds = np.linspace(v_lo, v_hi, SPEED_GRID_POINTS)
    ns = model.n_range()
    ok = np.asarray(model.feasibility_margin(ns, speeds[None, :]) >= 0)
    rows, cols = np.nonzero(ok[:, :-1] & ~ok[:, 1:])
    n_cut = ns[rows, 0]
    v_cut = _refine_breakpoints(model, n_cut, speeds[cols], speeds[cols + 1])
    top = np.flatnonzero(ok[:, -1])
    return (
        np.concatenate([n_cut, ns[top, 0]]),
        np.concatenate([v_cut, np.full(len(top), speeds[-1])]),
    )


def solve(model: Model) -> Plan:
    """The breakpoint method of eqs. (29)-(32): the global optimum lies at a breakpoint of D_opt|v_C."""
    n_b, v_b = breakpoints(model)
    if len(n_b) == 0:
        return infeasible_plan(model, why_infeasible(model))
    values = model.d_opt_objective(n_b, v_b)
    best = int(np.argmin(values))
    n, v_c = int(n_b[best]), float(v_b[best])
    return make_plan(model, n, float(model.d_opt(n, v_c)), v_c)


def why_infeasible(model: Model) -> str:
    """Explain an empty feasible set in traffic terms."""
    v_lo, v_hi = model.speed_range()
    ramp = model.lam * SECONDS_PER_HOUR
    main = model.q_o * SECONDS_PER_HOUR
    if np.all(model.omega(np.linspace(v_lo, v_hi, 50)) <= 0):
        return (
            f"no cooperative speed in [{mps_to_kmh(v_lo):.1f}, {mps_to_kmh(model.v_o):.1f}) km/h compresses "
            f"{main:.0f} veh/h into a denser state C (shockwave speed <= 0)"
        )
    if model.params.ramp_m is not None:
        free = dataclasses.replace(model, params=dataclasses.replace(model.params, ramp_m=None))
        if len(breakpoints(free)[0]) > 0:
            return (
                f"ramp demand {ramp:.0f} veh/h at mainline {main:.0f} veh/h needs platoons whose queue "
                f"(2 n places of {model.params.standstill_spacing_m:.2f} m, constraint f) does not fit on "
                f"the {model.params.ramp_m:g} m ramp"
            )
    return (
        f"ramp demand {ramp:.0f} veh/h is more than CoMC can serve at mainline {main:.0f} veh/h "
        f"with n <= {model.params.max_platoon_size}: for every n and v_C the gap and acceleration "
        "constraints (a, d) need a longer speed-change distance than the shockwave constraint (b) allows"
    )


def plan_for(params: PlannerParams, main_vph: float, ramp_vph: float, variant: Variant = "tabulated") -> Plan:
    """Plan for a demand pair in veh/h (the usual entry point)."""
    model = Model(params, main_vph / SECONDS_PER_HOUR, ramp_vph / SECONDS_PER_HOUR, variant)
    return solve(model)
