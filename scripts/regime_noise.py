"""The adaptive plan inputs on synthetic Poisson counts: steady-state flapping against step following.

Feeds :class:`comc_sim.controllers.adaptive.regime.Regime` (the adaptive controller's own logic,
with its ``[adaptive]`` parameters and the ``min_plan_dwell_s`` between input changes) 60 s loop
counts drawn from a Poisson stream, no SUMO. For each steady rate it prints how often the input
changes in a 7200 s run and its mean error once 900 s are counted; for a step of the rate (by
default the ramp-surge scenario's 300 -> 500 -> 300 veh/h at 2400 and 4800 s) how long the input
takes to come within ``--band`` of the new rate (median and 90th percentile over the seeds). The
counts are Poisson: the mainline's real counts are slightly over-dispersed (docs/adaptive.md), so
this is the best case of the estimator, and its trade-off: a tighter band, a shorter window or
fewer standard errors follow a step sooner and flap more in steady traffic.

    .venv/bin/python scripts/regime_noise.py [--seeds 200] [--band 0.15] [--set replan_se_band=3.0 ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
from collections.abc import Callable

import numpy as np

from comc_sim.controllers.adaptive.estimator import Interval, LoopEstimator
from comc_sim.controllers.adaptive.regime import Regime
from comc_sim.corridor.adaptive_spec import AdaptiveSpec

INTERVAL_S = 60.0
"""Loop interval (s): the adaptive controller's ``loop_period_s``."""
HORIZON_S = 7200.0
"""Length of each synthetic run (s)."""
SETTLED_S = 900.0
"""The steady-state error is averaged from this time on (s)."""
STEADY_VPH = {
    "mainline 1800 veh/h": 1800.0,
    "ramp 300 veh/h": 300.0,
    "ramp 400 veh/h": 400.0,
    "ramp 500 veh/h": 500.0,
}
"""The steady rates checked: the paper's mainline and its ramp rates."""
STEP = (300.0, 500.0, 2400.0, 4800.0)
"""The step checked: from, to (veh/h), up at, back down at (s): the ramp-surge scenario's ramp."""


def inputs(
    rate_vph: Callable[[float], float], spec: AdaptiveSpec, seed: int
) -> list[tuple[float, float | None]]:
    """(interval end s, plan input veh/h or None) of one run, as the controller's re-planning sets it."""
    rng = np.random.default_rng(seed)
    loop = LoopEstimator(max(spec.regime_window_s, spec.plan_window_s, spec.activation_window_s) + INTERVAL_S)
    regime = Regime(spec)
    last_change_s = -math.inf
    out: list[tuple[float, float | None]] = []
    for k in range(1, round(HORIZON_S / INTERVAL_S) + 1):
        end_s = k * INTERVAL_S
        mean = rate_vph(end_s - INTERVAL_S / 2) * INTERVAL_S / 3600.0
        loop.add(Interval(end_s, INTERVAL_S, int(rng.poisson(mean)), math.nan))
        if end_s >= spec.min_coverage_s:
            proposed = regime.proposal(loop, end_s)
            dwelt = end_s - last_change_s >= spec.min_plan_dwell_s - 1e-9
            if proposed is not None and (regime.input_vph is None or dwelt):
                regime.input_vph, last_change_s = proposed, end_s
        out.append((end_s, regime.input_vph))
    return out


def changes(trace: list[tuple[float, float | None]]) -> int:
    """How often the input changed after it was first set."""
    values = [v for _, v in trace if v is not None]
    return sum(a != b for a, b in itertools.pairwise(values))


def following_s(
    trace: list[tuple[float, float | None]], from_s: float, target_vph: float, band: float
) -> float:
    """Time (s) from ``from_s`` until the input is within ``band`` of ``target_vph`` (NaN: never)."""
    for t, v in trace:
        if t >= from_s and v is not None and abs(v - target_vph) <= band * target_vph:
            return t - from_s
    return math.nan


def spec_with(settings: list[str]) -> AdaptiveSpec:
    """The default ``[adaptive]`` parameters with ``key=value`` overrides (numbers)."""
    spec = AdaptiveSpec()
    fields = {f.name for f in dataclasses.fields(AdaptiveSpec)}
    for item in settings:
        key, _, value = item.partition("=")
        if key not in fields or not value:
            raise SystemExit(f"--set {item!r}: expected KEY=NUMBER with KEY one of the [adaptive] keys")
        spec = dataclasses.replace(spec, **{key: float(value)})
    return spec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--band", type=float, default=0.15, help="step followed once within this fraction")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="an [adaptive] key")
    args = parser.parse_args()
    spec = spec_with(args.set)
    seeds = range(args.seeds)
    for name, vph in STEADY_VPH.items():
        traces = [inputs(lambda _t, q=vph: q, spec, seed) for seed in seeds]
        errors = [
            np.mean([abs(v - vph) / vph for t, v in tr if v is not None and t >= SETTLED_S]) for tr in traces
        ]
        flaps, error = np.mean([changes(tr) for tr in traces]), 100 * np.mean(errors)
        print(f"steady {name}: input changes per {HORIZON_S:g} s {flaps:.2f}, mean error {error:.1f} %")
    low, high, up_s, down_s = STEP
    traces = [inputs(lambda t: high if up_s <= t < down_s else low, spec, seed) for seed in seeds]
    for label, at_s, target in (("up", up_s, high), ("down", down_s, low)):
        times = np.array([following_s(tr, at_s, target, args.band) for tr in traces]) / 60.0
        print(
            f"step {label} to {target:g} veh/h at {at_s:g} s: within {100 * args.band:g} % after "
            f"median {np.nanmedian(times):.1f} min, 90th percentile {np.nanpercentile(times, 90):.1f} min, "
            f"never in {int(np.isnan(times).sum())} of {len(times)}"
        )


if __name__ == "__main__":
    main()
