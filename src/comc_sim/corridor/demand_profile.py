"""Time-varying demand: a piecewise-constant flow profile per stream, Poisson within each piece.

A profile is a list of ``[start_s, flow_vph]`` pieces in the scenario's ``[demand]`` table
(``main_profile``, ``ramp_profile``): each flow holds from its start to the next piece's start, the
last to the end of the run. The first piece starts at 0 s. Without a profile a stream runs at its
constant ``main_vph`` / ``ramp_vph`` (and its arrivals are exactly those of a constant scenario).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from comc_sim.config import ConfigError

Profile = tuple[tuple[float, float], ...]
"""Pieces of a demand profile: (start s, flow veh/h), starts increasing from 0."""

MAX_FLOW_VPH = 5000.0
"""Largest flow of a piece (the same bound as ``main_vph`` / ``ramp_vph``)."""

MAX_START_S = 86400.0
"""Latest start of a piece (the longest run)."""


def check_profile(key: str, profile: Profile) -> None:
    """Pieces of two numbers, the first starting at 0 s, starts strictly increasing, flows in range."""
    if not profile:
        return
    previous = -math.inf
    for i, piece in enumerate(profile):
        where = f"{key}[{i}]"
        if len(piece) != 2:
            raise ConfigError(f"{where} = {list(piece)!r}: expected [start_s, flow_vph], two numbers")
        start_s, flow_vph = piece
        if not (math.isfinite(start_s) and math.isfinite(flow_vph)):
            raise ConfigError(f"{where} = {list(piece)!r}: not finite numbers")
        if i == 0 and start_s != 0.0:
            raise ConfigError(f"{where}: start_s = {start_s:g} s; the first piece must start at 0 s")
        if start_s <= previous or start_s > MAX_START_S:
            raise ConfigError(
                f"{where}: start_s = {start_s:g} s is out of range; "
                f"allowed ({previous:g}, {MAX_START_S:g}] s (starts strictly increasing)"
            )
        if not 0.0 <= flow_vph <= MAX_FLOW_VPH:
            raise ConfigError(
                f"{where}: flow_vph = {flow_vph:g} is out of range; allowed [0.0, {MAX_FLOW_VPH:g}] veh/h"
            )
        previous = start_s


def flow_at(profile: Profile, constant_vph: float, t_s: float) -> float:
    """Demanded flow (veh/h) at time ``t_s``: the piece in force then, or the constant flow."""
    flow = constant_vph
    for start_s, piece_vph in profile:
        if start_s > t_s:
            break
        flow = piece_vph
    return flow


def pieces(profile: Profile, constant_vph: float, duration_s: float) -> list[tuple[float, float, float]]:
    """(start s, end s, flow veh/h) of every piece that lies within [0, duration_s)."""
    if not profile:
        return [(0.0, duration_s, constant_vph)]
    out = []
    for i, (start_s, flow_vph) in enumerate(profile):
        end_s = profile[i + 1][0] if i + 1 < len(profile) else duration_s
        if start_s < duration_s:
            out.append((start_s, min(end_s, duration_s), flow_vph))
    return out


def mean_flow_vph(profile: Profile, constant_vph: float, t0_s: float, t1_s: float) -> float:
    """Mean demanded flow over [t0_s, t1_s) (veh/h)."""
    if t1_s <= t0_s:
        return flow_at(profile, constant_vph, t0_s)
    total = 0.0
    for start_s, end_s, flow_vph in pieces(profile, constant_vph, t1_s):
        total += flow_vph * max(0.0, min(end_s, t1_s) - max(start_s, t0_s))
    return total / (t1_s - t0_s)


def piecewise_times_s(
    profile: Profile,
    duration_s: float,
    rng: np.random.Generator,
    poisson: Callable[[float, float, np.random.Generator], npt.NDArray[np.float64]],
) -> npt.NDArray[np.float64]:
    """Arrival times of a piecewise Poisson process: each piece drawn in turn from the same ``rng``.

    ``poisson(flow_vph, length_s, rng)`` draws one piece's times from 0 (:func:`demand.poisson_times_s`).
    """
    chunks = [
        start_s + poisson(flow_vph, end_s - start_s, rng)
        for start_s, end_s, flow_vph in pieces(profile, 0.0, duration_s)
    ]
    times = np.concatenate(chunks) if chunks else np.empty(0)
    return np.asarray(np.round(times, 2), dtype=np.float64)
