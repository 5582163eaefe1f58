"""``comc plan`` and the planner plots (Fig. 5 and Fig. 6)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from comc_sim.cli.app import app, fail, plot_app
from comc_sim.cli.checks import check_finite, check_image
from comc_sim.config import ConfigError, read_toml
from comc_sim.planner.inputs import PlannerParams, load_paper, mps_to_kmh, parse_params
from comc_sim.planner.plan import VARIANTS, Plan, Variant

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


def table4_text(variant: Variant, params_path: Path | None) -> str:
    """Our plans for the six scenarios of Table IV beside the paper's, with the differences."""
    from comc_sim.planner.model import plan_for

    spec = load_paper()
    params = load_params(params_path)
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
    main: Annotated[float | None, typer.Option("--main", help="Mainline flow (veh/h).")] = None,
    ramp: Annotated[float | None, typer.Option("--ramp", help="Ramp arrival flow (veh/h).")] = None,
    variant: VariantOption = "tabulated",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    table4: Annotated[
        bool, typer.Option("--table4", help="Our six plans beside the paper's Table IV.")
    ] = False,
    params: ParamsOption = None,
) -> None:
    """Compute the optimal CoMC plan (n, v_C, d) for a demand pair; exit 2 if none is feasible."""
    from comc_sim.planner.model import plan_for

    chosen = check_variant(variant)
    try:
        if table4:
            typer.echo(table4_text(chosen, params))
            return
        if main is None or ramp is None:
            raise fail("give --main VPH and --ramp VPH (or --table4)")
        check_finite("--main", main)
        check_finite("--ramp", ramp)
        result = plan_for(load_params(params), main, ramp, chosen)
    except ConfigError as err:
        raise fail(str(err)) from err
    typer.echo(json.dumps(result.as_json(), indent=2) if as_json else format_plan(result))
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
