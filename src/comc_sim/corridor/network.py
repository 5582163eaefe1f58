"""The case-study corridor of Section IV-A: a geometry dataclass, its plain XML and the netconvert build.

A freeway of ``main_lanes`` lanes (``main_up``; one in the paper) meets a single-lane on-ramp
(``ramp``) at the merge point MP; both feed the acceleration-lane edge (``acc``, one lane more than
the freeway) whose lane 0 is a dead end, followed by ``main_down``. The acceleration lane joins the
rightmost lane, the merge lane. Connections are explicit (SUMO-NOTES: netconvert otherwise crosses
them). Lane indices count from the right, as SUMO's do: mainline lane k is lane k of ``main_up`` and
``main_down`` and lane k + 1 of ``acc``.
"""

from __future__ import annotations

import importlib
import json
import math
import re
import shutil
import subprocess
from dataclasses import asdict, dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

from comc_sim.config import ConfigError
from comc_sim.planner.inputs import kmh_to_mps

MAIN_UP = "main_up"
"""Mainline edge upstream of MP."""
RAMP = "ramp"
"""On-ramp edge ending at MP (at the ramp meter's stop line when the corridor has one)."""
RAMP_END = "ramp_end"
"""On-ramp edge from a ramp meter's stop line to MP (only in a corridor with a meter)."""
METER_NODE = "n_meter"
"""The ramp meter's node: a traffic light with the one connection ``ramp`` -> ``ramp_end``."""
ACC = "acc"
"""Edge of the acceleration lane (lane 0: the dead-end acceleration lane, lanes 1.. the through lanes)."""
MAIN_DOWN = "main_down"
"""Mainline edge downstream of the end of the acceleration lane."""

MAIN_ROUTE = (MAIN_UP, ACC, MAIN_DOWN)
"""Edges of a mainline trip."""
RAMP_ROUTE = (RAMP, ACC, MAIN_DOWN)
"""Edges of a ramp trip."""
METERED_RAMP_ROUTE = (RAMP, RAMP_END, ACC, MAIN_DOWN)
"""Edges of a ramp trip through a ramp meter."""

NET_STEM = "corridor"
"""File stem of the built network (``corridor.net.xml`` and its plain XML sources)."""

RAMP_OFFSET_M = 60.0
"""Lateral offset (m) of the ramp's upstream end from the mainline axis (drawing only; lengths are set)."""


def default_network_dir() -> Path:
    """The committed ``networks`` folder (packaged copy or the repository's)."""
    package = Path(__file__).resolve().parents[1]  # src/comc_sim
    packaged = package / "data" / "networks"
    if packaged.is_dir():
        return packaged
    return package.parents[1] / "networks"


MAX_MAIN_LANES = 4
"""Most mainline lanes a corridor may have."""

LANE_SUFFIX = re.compile(r"^(?P<base>.+)_L(?P<lane>\d+)$")
"""A mainline detector on one lane of a multi-lane freeway: its id is the single-lane id plus ``_L<k>``."""


def lane_detector_id(base: str, main_lane: int, main_lanes: int) -> str:
    """Id of the detector ``base`` on mainline lane ``main_lane``: ``base`` itself on a one-lane freeway."""
    return base if main_lanes == 1 else f"{base}_L{main_lane}"


def split_lane_detector(detector: str) -> tuple[str, int]:
    """(single-lane id, mainline lane) of a detector id; lane 0 for an id without a lane."""
    match = LANE_SUFFIX.match(detector)
    if match is None:
        return detector, 0
    return match["base"], int(match["lane"])


KEEP_OUT = "authority"
"""Lane ``changeRight`` value that lets no ordinary vehicle change right from the merge lane into the
acceleration lane (an empty value would not forbid everyone: SUMO #15241)."""


@dataclass(frozen=True)
class CorridorGeometry:
    """Lengths (m) and design speeds (m/s) of the corridor; every position is relative to MP."""

    upstream_m: float = field(default=2000.0, metadata={"range": (100.0, 20000.0), "unit": "m"})
    """Mainline length upstream of MP."""
    acc_lane_m: float = field(default=240.0, metadata={"range": (10.0, 2000.0), "unit": "m"})
    """Acceleration-lane length, from MP."""
    downstream_m: float = field(default=500.0, metadata={"range": (200.0, 20000.0), "unit": "m"})
    """Mainline length downstream of the end of the acceleration lane."""
    ramp_m: float = field(default=700.0, metadata={"range": (50.0, 5000.0), "unit": "m"})
    """On-ramp length up to MP."""
    main_speed_kmh: float = field(
        default=120.0, metadata={"range": (0.0, 200.0), "open": "lo", "unit": "km/h"}
    )
    """Design speed of the mainline and the acceleration-lane edge."""
    ramp_speed_kmh: float = field(
        default=60.0, metadata={"range": (0.0, 200.0), "open": "lo", "unit": "km/h"}
    )
    """Design speed of the on-ramp."""
    ramp_meter_m: float = field(default=0.0, metadata={"range": (0.0, 5000.0), "unit": "m"})
    """Stop line of a ramp meter (a traffic light) this far upstream of MP; 0: no meter."""
    main_lanes: int = field(default=1, metadata={"range": (1, MAX_MAIN_LANES), "unit": "lanes"})
    """Mainline lanes upstream and downstream of the acceleration lane (1: the paper's freeway)."""

    @property
    def multilane(self) -> bool:
        """Whether the freeway has more than one lane."""
        return self.main_lanes > 1

    def acc_lane_index(self, main_lane: int) -> int:
        """Lane index on ``acc`` of mainline lane ``main_lane`` (lane 0 there is the acceleration lane)."""
        return main_lane + 1

    def lanes(self, edge: str) -> int:
        """How many lanes ``edge`` has: the mainline's N, the acceleration lane's edge N + 1, the ramp's 1."""
        if edge == ACC:
            return self.main_lanes + 1
        return self.main_lanes if edge in MAIN_ROUTE else 1

    def main_lane_of(self, edge: str, lane_index: int) -> int:
        """Mainline lane of a SUMO lane index on a mainline edge; -1 for the acceleration lane."""
        return lane_index - 1 if edge == ACC else lane_index

    @property
    def metered(self) -> bool:
        """Whether the ramp has a meter."""
        return self.ramp_meter_m > 0

    @property
    def main_speed_mps(self) -> float:
        """Mainline design speed (m/s)."""
        return kmh_to_mps(self.main_speed_kmh)

    @property
    def ramp_speed_mps(self) -> float:
        """Ramp design speed (m/s)."""
        return kmh_to_mps(self.ramp_speed_kmh)

    def edge_lengths_m(self) -> dict[str, float]:
        """Length of each edge (m)."""
        lengths = {
            MAIN_UP: self.upstream_m,
            RAMP: self.ramp_m - self.ramp_meter_m,
            ACC: self.acc_lane_m,
            MAIN_DOWN: self.downstream_m,
        }
        if self.metered:
            lengths[RAMP_END] = self.ramp_meter_m
        return lengths

    def edge_speeds_mps(self) -> dict[str, float]:
        """Design speed of each edge (m/s)."""
        return {
            MAIN_UP: self.main_speed_mps,
            RAMP: self.ramp_speed_mps,
            RAMP_END: self.ramp_speed_mps,
            ACC: self.main_speed_mps,
            MAIN_DOWN: self.main_speed_mps,
        }

    def route(self, stream: str) -> tuple[str, ...]:
        """Edges of a trip of ``stream`` ("main" or "ramp")."""
        if stream == "main":
            return MAIN_ROUTE
        return METERED_RAMP_ROUTE if self.metered else RAMP_ROUTE

    def edge_start_x_m(self, edge: str) -> float:
        """Signed position of an edge's upstream end relative to MP (m)."""
        return {
            MAIN_UP: -self.upstream_m,
            RAMP: -self.ramp_m,
            RAMP_END: -self.ramp_meter_m,
            ACC: 0.0,
            MAIN_DOWN: self.acc_lane_m,
        }[edge]

    def ramp_place(self, x_m: float) -> tuple[str, float]:
        """(edge, lane position) of a point on the ramp ``x_m`` from MP (-ramp_m < x_m < 0)."""
        if self.metered and x_m >= -self.ramp_meter_m:
            return RAMP_END, self.ramp_meter_m + x_m
        return RAMP, self.ramp_m + x_m

    def x_m(self, edge: str, pos_m: float) -> float:
        """Signed distance to MP of lane position ``pos_m`` on ``edge`` (negative upstream)."""
        return self.edge_start_x_m(edge) + pos_m

    def trip_length_m(self, stream: str) -> float:
        """Length of a whole trip of ``stream`` (m)."""
        lengths = self.edge_lengths_m()
        return sum(lengths[e] for e in self.route(stream))

    def ideal_time_s(self, stream: str, start_m: float, end_m: float) -> float:
        """Free-flow time (s) between trip distances ``start_m`` and ``end_m`` at each link's design speed."""
        lengths = self.edge_lengths_m()
        speeds = self.edge_speeds_mps()
        total = 0.0
        edge_start = 0.0
        for edge in self.route(stream):
            edge_end = edge_start + lengths[edge]
            overlap = max(0.0, min(end_m, edge_end) - max(start_m, edge_start))
            total += overlap / speeds[edge]
            edge_start = edge_end
        return total

    def validate(self) -> None:
        """Cross-field checks: the ramp is not faster than the mainline; a meter lies on the ramp."""
        if self.ramp_speed_kmh > self.main_speed_kmh:
            raise ConfigError(
                f"ramp_speed_kmh = {self.ramp_speed_kmh} exceeds main_speed_kmh = {self.main_speed_kmh}"
            )
        if self.ramp_meter_m >= self.ramp_m:
            raise ConfigError(
                f"ramp_meter_m = {self.ramp_meter_m:g} m; allowed [0, {self.ramp_m:g}) m (on the ramp)"
            )


def plain_xml(geometry: CorridorGeometry) -> dict[str, str]:
    """The netconvert plain XML (nodes, edges, connections) of ``geometry``, keyed by file suffix."""
    g = geometry
    ramp_dx = math.sqrt(max(g.ramp_m**2 - RAMP_OFFSET_M**2, 1.0))
    nodes = [
        ("n_main_start", -g.upstream_m, 0.0),
        ("n_ramp_start", -ramp_dx, -RAMP_OFFSET_M),
        ("n_mp", 0.0, 0.0),
        ("n_acc_end", g.acc_lane_m, 0.0),
        ("n_main_end", g.acc_lane_m + g.downstream_m, 0.0),
    ]
    if g.metered:  # on the straight line from the ramp's start to MP
        share = g.ramp_meter_m / g.ramp_m
        nodes.append((METER_NODE, -ramp_dx * share, -RAMP_OFFSET_M * share))
    kinds = {"n_mp": "priority", "n_acc_end": "priority", METER_NODE: "traffic_light"}
    nod = ["<nodes>"]
    for node_id, x, y in nodes:
        kind = kinds.get(node_id, "dead_end")
        nod.append(f'    <node id="{node_id}" x="{x:.3f}" y="{y:.3f}" type="{kind}" radius="0"/>')
    nod.append("</nodes>")
    ramp_to = METER_NODE if g.metered else "n_mp"
    lanes = g.main_lanes
    edges = [
        (MAIN_UP, "n_main_start", "n_mp", lanes, g.main_speed_mps, g.upstream_m, 3),
        (RAMP, "n_ramp_start", ramp_to, 1, g.ramp_speed_mps, g.ramp_m - g.ramp_meter_m, 2),
        (ACC, "n_mp", "n_acc_end", lanes + 1, g.main_speed_mps, g.acc_lane_m, 3),
        (MAIN_DOWN, "n_acc_end", "n_main_end", lanes, g.main_speed_mps, g.downstream_m, 3),
    ]
    if g.metered:
        edges.append((RAMP_END, METER_NODE, "n_mp", 1, g.ramp_speed_mps, g.ramp_meter_m, 2))
    edg = ["<edges>"]
    for edge_id, frm, to, count, speed, length, prio in edges:
        head = (
            f'    <edge id={quoteattr(edge_id)} from={quoteattr(frm)} to={quoteattr(to)} numLanes="{count}"'
            f' speed="{speed:.6f}" length="{length:.3f}" priority="{prio}"'
        )
        if edge_id == ACC and g.multilane:
            # On one lane, lcKeepRight = lcSpeedGain = 0 keep mainline vehicles out of the acceleration
            # lane; on more, those return to SUMO's values, and the merge lane forbids the change.
            edg.append(head + ">")
            edg.append(f'        <lane index="{g.acc_lane_index(0)}" changeRight="{KEEP_OUT}"/>')
            edg.append("    </edge>")
        else:
            edg.append(head + "/>")
    edg.append("</edges>")
    ramp_in = RAMP_END if g.metered else RAMP
    con = ["<connections>"]
    con.extend(
        f'    <connection from="{MAIN_UP}" to="{ACC}" fromLane="{k}" toLane="{g.acc_lane_index(k)}"/>'
        for k in range(lanes)
    )
    con.append(f'    <connection from="{ramp_in}" to="{ACC}" fromLane="0" toLane="0"/>')
    con.extend(
        f'    <connection from="{ACC}" to="{MAIN_DOWN}" fromLane="{g.acc_lane_index(k)}" toLane="{k}"/>'
        for k in range(lanes)
    )
    if g.metered:
        con.append(f'    <connection from="{RAMP}" to="{RAMP_END}" fromLane="0" toLane="0"/>')
    con.append("</connections>")
    return {
        "nod.xml": "\n".join(nod) + "\n",
        "edg.xml": "\n".join(edg) + "\n",
        "con.xml": "\n".join(con) + "\n",
    }


NETCONVERT_OPTIONS = (
    "--no-internal-links",
    "true",
    "--junctions.corner-detail",
    "0",
    "--offset.disable-normalization",
    "true",
    "--no-turnarounds",
    "true",
    "--precision",
    "4",
)
"""netconvert options: no internal lanes (trip length is the sum of edge lengths), no normalisation,
speeds to 4 decimals (the default 2 would turn 120 km/h into 33.33 m/s)."""


def sumo_tool(name: str) -> str:
    """Path of a SUMO program (``sumo``, ``netconvert``) from the eclipse-sumo wheel, or on PATH."""
    try:
        sumo = importlib.import_module("sumo")
        candidate = Path(sumo.SUMO_HOME) / "bin" / name
        if candidate.exists():
            return str(candidate)
    except ImportError:  # pragma: no cover - eclipse-sumo is a dependency
        pass
    found = shutil.which(name)
    if found is None:
        raise RuntimeError(f"{name} not found: install eclipse-sumo")
    return found


def netconvert_binary() -> str:
    """Path of netconvert."""
    return sumo_tool("netconvert")


def build_network(geometry: CorridorGeometry, out_dir: Path) -> Path:
    """Write the plain XML of ``geometry`` and run netconvert; return the ``.net.xml`` path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for suffix, text in plain_xml(geometry).items():
        (out_dir / f"{NET_STEM}.{suffix}").write_text(text)
    net_path = out_dir / f"{NET_STEM}.net.xml"
    cmd = [
        netconvert_binary(),
        "--node-files", f"{NET_STEM}.nod.xml",
        "--edge-files", f"{NET_STEM}.edg.xml",
        "--connection-files", f"{NET_STEM}.con.xml",
        "--output-file", net_path.name,
        "--no-warnings", "true",
        *NETCONVERT_OPTIONS,
    ]  # fmt: skip
    subprocess.run(cmd, cwd=out_dir, check=True, capture_output=True, text=True)
    # drop netconvert's build timestamp so an unchanged geometry gives byte-identical files
    net_path.write_text(re.sub(r"generated on \S+ by", "generated by", net_path.read_text(), count=1))
    (out_dir / f"{NET_STEM}.geometry.json").write_text(json.dumps(asdict(geometry), indent=2) + "\n")
    return net_path


def committed_geometry(net_dir: Path | None = None) -> CorridorGeometry | None:
    """The geometry the committed network was built from, or None if there is none."""
    path = (net_dir or default_network_dir()) / f"{NET_STEM}.geometry.json"
    if not path.exists():
        return None
    return CorridorGeometry(**json.loads(path.read_text()))


def network_for(geometry: CorridorGeometry, scratch_dir: Path) -> Path:
    """The committed net if it was built from ``geometry``, else a fresh build in ``scratch_dir``."""
    net_dir = default_network_dir()
    if committed_geometry(net_dir) == geometry:
        return net_dir / f"{NET_STEM}.net.xml"
    return build_network(geometry, scratch_dir)
