"""``comc plan`` and the planner plots (Fig. 5 and Fig. 6)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from comc_sim.cli.app import app, fail, plot_app
from comc_sim.cli.checks import check_finite, check_image
from comc_sim.config import ConfigError, read_toml
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.planner.inputs import PlannerParams, load_paper, mps_to_kmh, parse_params
from comc_sim.planner.plan import STORAGE_BINDING, VARIANTS, Plan, Variant

if TYPE_CHECKING:
    from comc_sim.planner.multilane import LanePlan

RAMP_M_DEFAULT = CorridorGeometry().ramp_m
"""The built-in corridor's ramp (m): constraint f's default."""
RAMP_M_MAX = 10000.0
"""The longest ``--ramp-m`` (m)."""

ParamsOption = Annotated[
    Path | None,
    typer.Option(
        "--params",
        help="TOML with [planner] and [vehicle] tables (default: Table III, scenarios/paper.toml).",
    ),
]
VariantOption = Annotated[
    str, typer.Option("--variant", help="Gap constraint a: 'tabulated' (default) or 'printed' (eqs. 23-24).")
]


def load_params(path: Path | None) -> PlannerParams:
    """Planner parameters from ``path`` or the built-in Table III."""
    if path is None:
        return load_paper().params
    return parse_params(read_toml(path), str(path))


RampOption = Annotated[
    float,
    typer.Option(
        "--ramp-m",
        help="The ramp's length from its entry to MP (m), the queue's room: constraint f (default: the "
        "built-in corridor's).",
    ),
]
NoStorageOption = Annotated[
    bool, typer.Option("--no-storage", help="Leave out constraint f, the ramp's storage (the paper's model).")
]


def with_storage(params: PlannerParams, ramp_m: float, no_storage: bool) -> PlannerParams:
    """``params`` with constraint f on a ramp of ``ramp_m`` metres (checked), or without it."""
    if no_storage:
        return dataclasses.replace(params, ramp_m=None)
    check_finite("--ramp-m", ramp_m)
    if not 0 < ramp_m <= RAMP_M_MAX:
        raise fail(f"--ramp-m {ramp_m:g}: allowed (0, {RAMP_M_MAX:g}] m")
    return dataclasses.replace(params, ramp_m=ramp_m)


def without_storage(
    stored: PlannerParams, plan: Plan, main: float, ramp: float, variant: Variant
) -> Plan | None:
    """The plan without constraint f where f binds in ``plan`` or leaves none; None where f changes none."""
    from comc_sim.planner.model import plan_for

    if stored.ramp_m is None or (plan.feasible and STORAGE_BINDING not in plan.binding):
        return None
    return plan_for(dataclasses.replace(stored, ramp_m=None), main, ramp, variant)


def storage_text(plan: Plan, free: Plan, params: PlannerParams) -> str:
    """What constraint f, the ramp's storage, does to ``plan``: ``free`` is the plan without it."""
    if not free.feasible:
        return ""
    has = params.queue_places(free.wait_position_m)
    need = f"the optimum without it, n = {free.n}, needs {2 * free.n} places and the ramp has {has:.1f}"
    if not plan.feasible:
        return f"  ramp storage (f): no plan fits the ramp; {need} (D = {free.delay_veh_s_per_h:.0f} veh s/h)"
    extra = plan.delay_veh_s_per_h - free.delay_veh_s_per_h
    return (
        f"  ramp storage (f) binds: {need}; with f, D = {plan.delay_veh_s_per_h:.0f} veh s/h against "
        f"{free.delay_veh_s_per_h:.0f} without it ({extra:+.0f} veh s/h, "
        f"{100 * extra / free.delay_veh_s_per_h:+.1f} %)"
    )


def check_variant(variant: str) -> Variant:
    """The variant name, or a clear error."""
    for known in VARIANTS:
        if variant == known:
            return known
    raise fail(f"--variant {variant!r} unknown; allowed: {', '.join(VARIANTS)}")


def format_plan(plan: Plan) -> str:
    """A plan as the text a traffic engineer needs to execute and check it."""
    head = (
        f"CoMC plan for mainline {plan.main_vph:.0f} veh/h, ramp {plan.ramp_vph:.0f} veh/h ({plan.variant})"
    )
    if not plan.feasible:
        return f"{head}\n  infeasible: {plan.reason}"
    rows = [
        ("platoon size n", f"{plan.n}", "veh"),
        ("cooperative speed v_C", f"{mps_to_kmh(plan.v_c_mps):.2f}", "km/h"),
        ("speed-change distance d (SC -> MP)", f"{plan.d_m:.1f}", "m"),
        ("waiting position S (WP -> MP), eq. 17", f"{plan.wait_position_m:.1f}", "m"),
        ("ramp braking distance S_BR, eq. 13", f"{plan.braking_distance_m:.1f}", "m"),
        ("queue places WP -> S_BR from the entry (f)", f"{plan.queue_places:.1f}", "veh")
        if math.isfinite(plan.queue_places)
        else ("queue places (f)", "no limit", ""),
        ("platoon acceleration a, eq. 16", f"{plan.a_mps2:.3f}", "m/s^2"),
        ("acceleration time t_ACC, eq. 15", f"{plan.t_acc_s:.2f}", "s"),
        ("state C headway h_C", f"{plan.h_c_s:.3f}", "s"),
        ("state C flow q_C", f"{plan.q_c_vph:.0f}", "veh/h"),
        ("state C density k_C", f"{plan.k_c_vpkm:.2f}", "veh/km"),
        ("state O headway h_O", f"{plan.h_o_s:.3f}", "s"),
        ("shockwave speed omega, eq. 4", f"{mps_to_kmh(plan.omega_mps):.2f}", "km/h"),
        ("cooperative vehicles m, eq. 10 (relaxed)", f"{plan.m} ({plan.m_relaxed:.2f})", "veh"),
        ("shockwave dissipation T_sw, eq. 8", f"{plan.t_sw_s:.1f}", "s"),
        ("cycle length I, eq. 21", f"{plan.cycle_s:.1f}", "s"),
        ("cycle rate r, eq. 22", f"{plan.cycles_per_hour:.2f}", "1/h"),
        ("created gap G_create, eq. 23", f"{plan.g_create_s:.3f}", "s"),
        ("required gap G_require", f"{plan.g_require_s:.3f}", "s"),
        ("mainline delay per cycle, eq. 27", f"{plan.sum_main_delay_veh_s:.1f}", "veh s"),
        ("ramp delay per cycle, eq. 27", f"{plan.sum_ramp_delay_veh_s:.1f}", "veh s"),
        ("total delay D, eq. 1", f"{plan.delay_veh_s_per_h:.0f}", "veh s/h"),
        ("D with integer m, eq. 10", f"{plan.delay_exact_m_veh_s_per_h:.0f}", "veh s/h"),
        ("binding constraints", ", ".join(plan.binding) or "none", ""),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [head] + [f"  {name:<{width}}  {value:>12} {unit}" for name, value, unit in rows]
    return "\n".join(lines)


def format_lanes(plan: LanePlan) -> str:
    """A multi-lane plan: the lane flows and the courtesy moves, then the merge lane's CoMC plan."""
    ramp, variant = plan.merge.ramp_vph, plan.merge.variant
    head = f"CoMC plan for {plan.n_lanes} mainline lanes, ramp {ramp:.0f} veh/h ({variant})"
    flows_in = ", ".join(f"{q:.0f}" for q in plan.lane_flows_vph)
    rows = [
        ("lane flows, lane 0 (merge lane) first", flows_in, "veh/h"),
        (f"courtesy bound c_max ({plan.bound_by})", f"{plan.courtesy_bound_vph:.1f}", "veh/h"),
    ]
    if plan.feasible:
        rows += [
            ("courtesy flow c, lane 0 -> 1 before SC", f"{plan.courtesy_vph:.1f}", "veh/h"),
            (
                "lane flows after the courtesy moves",
                ", ".join(f"{q:.0f}" for q in plan.lane_flows_after_vph),
                "veh/h",
            ),
            (
                f"courtesy delay ({plan.courtesy_cost_s:.3f} s per move)",
                f"{plan.courtesy_delay_veh_s_per_h:.0f}",
                "veh s/h",
            ),
            ("total delay D(c)", f"{plan.delay_veh_s_per_h:.0f}", "veh s/h"),
        ]
    width = max(len(r[0]) for r in rows)
    lines = [head] + [f"  {name:<{width}}  {value:>12} {unit}" for name, value, unit in rows]
    if not plan.feasible:
        return "\n".join([*lines, f"  infeasible: {plan.reason}"])
    merge = "\n".join(f"  {line}" for line in format_plan(plan.merge).splitlines())
    return "\n".join([*lines, "merge lane (lane 0) after the courtesy moves:", merge])


def parse_lane_flows(text: str, n_lanes: int) -> tuple[float, ...]:
    """``--lane-flows Q0,Q1,...``: one finite flow (veh/h) per lane, lane 0 first, or a clear error."""
    example = ",".join(f"{1800 - 200 * lane}" for lane in range(n_lanes))
    hint = f"give {n_lanes} flows in veh/h, lane 0 (the merge lane) first, e.g. --lane-flows {example}"
    flows = []
    for item in text.split(","):
        try:
            value = float(item)
        except ValueError:
            raise fail(f"--lane-flows {text!r}: {item.strip()!r} is not a number; {hint}") from None
        check_finite("--lane-flows", value)
        flows.append(value)
    if len(flows) != n_lanes:
        raise fail(f"--lane-flows {text!r}: {len(flows)} flows for --lanes {n_lanes}; {hint}")
    return tuple(flows)


def lane_flows_from(main: float | None, lane_flows: str | None, lanes: int) -> tuple[tuple[float, ...], str]:
    """The lane flows from ``--main`` (split equally) or ``--lane-flows``, with the option they came from."""
    from comc_sim.planner.multilane import split_flow

    if lane_flows is None:
        if main is None:
            raise fail(f"give --main VPH (total over the {lanes} lanes) or --lane-flows, and --ramp VPH")
        return split_flow(main, lanes), f"--main {main:g} over {lanes} lanes"
    flows = parse_lane_flows(lane_flows, lanes)
    if main is not None and abs(sum(flows) - main) > 1e-6 * max(abs(main), 1.0):
        raise fail(
            f"--main {main:g} and --lane-flows {lane_flows!r} (sum {sum(flows):g}) disagree; "
            "give one of them, or make them agree"
        )
    return flows, f"--lane-flows {lane_flows!r}"


def lanes_plan(
    main: float | None,
    lane_flows: str | None,
    lanes: int,
    ramp: float | None,
    variant: Variant,
    courtesy: bool,
    params_path: Path | None,
    ramp_m: float = math.inf,
    no_storage: bool = True,
) -> LanePlan:
    """``comc plan --lanes N``: the lane flows from the options, checked, and the multi-lane plan."""
    from comc_sim.planner.multilane import DEFAULT_COURTESY, check_lane_flows, plan_lanes

    check_finite("--main", main)
    flows, where = lane_flows_from(main, lane_flows, lanes)
    if ramp is None:
        raise fail("give --ramp VPH")
    check_finite("--ramp", ramp)
    params = with_storage(load_params(params_path), ramp_m, no_storage)
    check_lane_flows(params, flows, where)
    return plan_lanes(params, flows, ramp, variant, DEFAULT_COURTESY if courtesy else None)


def table4_text(
    variant: Variant, params_path: Path | None, ramp_m: float = math.inf, no_storage: bool = True
) -> str:
    """Our plans for the six scenarios of Table IV beside the paper's, with the differences."""
    from comc_sim.planner.model import plan_for

    spec = load_paper()
    params = with_storage(load_params(params_path), ramp_m, no_storage)
    header = (
        f"Table IV reproduction ({variant} gap constraint)\n"
        f"{'':4}{'q_main':>7}{'q_ramp':>7} | {'n':>3}{'paper':>6} | {'v_C km/h':>9}{'paper':>8}{'diff':>7}"
        f" | {'d m':>7}{'paper':>6}{'diff %':>8} | {'D veh s/h':>10}"
    )
    lines = [header, "-" * len(header.splitlines()[1])]
    for row in spec.table4:
        plan = plan_for(params, row.demand.main_vph, row.demand.ramp_vph, variant)
        if not plan.feasible:
            lines.append(f"{row.name:4}{row.demand.main_vph:7.0f}{row.demand.ramp_vph:7.0f} | infeasible")
            continue
        v = mps_to_kmh(plan.v_c_mps)
        d_pct = 100 * (plan.d_m - row.paper.d_m) / row.paper.d_m
        lines.append(
            f"{row.name:4}{row.demand.main_vph:7.0f}{row.demand.ramp_vph:7.0f} | "
            f"{plan.n:3d}{row.paper.n:6d} | "
            f"{v:9.2f}{row.paper.v_c_kmh:8.2f}{v - row.paper.v_c_kmh:+7.2f} | "
            f"{plan.d_m:7.1f}{row.paper.d_m:6.0f}{d_pct:+8.2f} | {plan.delay_veh_s_per_h:10.0f}"
        )
    return "\n".join(lines)


@app.command()
def plan(
    main: Annotated[
        float | None, typer.Option("--main", help="Mainline flow (veh/h); with --lanes N, the total.")
    ] = None,
    ramp: Annotated[float | None, typer.Option("--ramp", help="Ramp arrival flow (veh/h).")] = None,
    lanes: Annotated[
        int, typer.Option("--lanes", help="Mainline lanes, 1-4; lane 0 is the one the ramp joins.")
    ] = 1,
    lane_flows: Annotated[
        str | None,
        typer.Option(
            "--lane-flows", help="Each lane's flow (veh/h), lane 0 first: Q0,Q1,... (one per lane)."
        ),
    ] = None,
    no_courtesy: Annotated[
        bool, typer.Option("--no-courtesy", help="No courtesy lane changes from lane 0 to lane 1.")
    ] = False,
    variant: VariantOption = "tabulated",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    table4: Annotated[
        bool, typer.Option("--table4", help="Our six plans beside the paper's Table IV.")
    ] = False,
    params: ParamsOption = None,
    ramp_m: RampOption = RAMP_M_DEFAULT,
    no_storage: NoStorageOption = False,
) -> None:
    """Compute the optimal CoMC plan (n, v_C, d) for a demand pair; exit 2 if none is feasible.

    With --lanes N > 1 the planner also picks the courtesy flow c moved from lane 0 to lane 1. The
    plan keeps 2 n standstill places on the ramp (constraint f, docs/planner.md); where that binds,
    it says what the plan without it would be and cost.
    """
    from comc_sim.planner.model import plan_for
    from comc_sim.planner.multilane import MAX_LANES

    chosen = check_variant(variant)
    if not 1 <= lanes <= MAX_LANES:
        raise fail(f"--lanes {lanes}: allowed whole numbers 1-{MAX_LANES}")
    result: Plan | LanePlan
    free: Plan | None = None
    try:
        if table4:
            if lanes != 1 or lane_flows is not None:
                raise fail("--table4 is the single-lane Table IV; drop --lanes and --lane-flows")
            typer.echo(table4_text(chosen, params, ramp_m, no_storage))
            return
        if lanes > 1:
            courtesy = not no_courtesy
            result = lanes_plan(main, lane_flows, lanes, ramp, chosen, courtesy, params, ramp_m, no_storage)
        else:
            if lane_flows is not None:  # one lane: the same as --main, and the same output
                main = lane_flows_from(main, lane_flows, 1)[0][0]
            if main is None or ramp is None:
                raise fail("give --main VPH and --ramp VPH (or --table4)")
            check_finite("--main", main)
            check_finite("--ramp", ramp)
            stored = with_storage(load_params(params), ramp_m, no_storage)
            result = plan_for(stored, main, ramp, chosen)
            free = without_storage(stored, result, main, ramp, chosen)
    except ConfigError as err:
        raise fail(str(err)) from err
    storage = storage_text(result, free, stored) if free is not None and isinstance(result, Plan) else ""
    if as_json:
        data = result.as_json()
        if free is not None and storage:
            data["without_storage"] = free.as_json()
        typer.echo(json.dumps(data, indent=2))
    else:
        typer.echo(format_plan(result) if isinstance(result, Plan) else format_lanes(result))
        if storage:
            typer.echo(storage)
    if not result.feasible:
        raise typer.Exit(2)


@plot_app.command("vc-curve")
def plot_vc_curve_cmd(
    out: Annotated[Path, typer.Option("-o", "--out", help="Output image (PNG, PDF, SVG).")],
    main: Annotated[float, typer.Option("--main", help="Mainline flow (veh/h).")] = 1800.0,
    ramp: Annotated[float, typer.Option("--ramp", help="Ramp arrival flow (veh/h).")] = 500.0,
    variant: VariantOption = "tabulated",
    params: ParamsOption = None,
) -> None:
    """Fig. 5: D_opt | v_C against v_C with the optimum marked."""
    from comc_sim.plots.planner import plot_vc_curve

    check_image(out)
    check_finite("--main", main)
    check_finite("--ramp", ramp)
    chosen = check_variant(variant)
    try:
        plot_vc_curve(load_params(params), main, ramp, out, chosen)
    except ConfigError as err:
        raise fail(str(err)) from err
    typer.echo(f"wrote {out}")


@plot_app.command("capacity")
def plot_capacity_cmd(
    out: Annotated[Path, typer.Option("-o", "--out", help="Output image (PNG, PDF, SVG).")],
    params: ParamsOption = None,
) -> None:
    """Fig. 6: the maximum ramp flow CoMC can serve against mainline flow, both variants."""
    from comc_sim.plots.planner import plot_capacity

    check_image(out)
    try:
        plot_capacity(load_params(params), out, load_paper().table4)
    except ConfigError as err:
        raise fail(str(err)) from err
    typer.echo(f"wrote {out}")
