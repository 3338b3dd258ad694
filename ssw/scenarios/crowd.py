"""``crowd``: the paper's dynamic-crowd scenarios (task 2): crossing, towards, ahead, random.

Geometry, in the *path frame* (x' along the robot's path, y' across it, origin at the centre
of the ``area_size_m`` square that the robot must cross; the path direction is random):

- robot start (-d/2, o), goal (+d/2, o), d ~ U[goal_min_m, goal_max_m], o ~ U(+-lateral_offset_m);
  the start heading is the path direction + U(+-heading_noise_rad).
- ``crossing``: pedestrians start anywhere in the area and walk along +-y' (perpendicular to the
  path, both directions), to and fro between the two sides of the area (``loop``).
- ``towards``: they start ahead of the robot and walk along -x' (against it) to beyond the
  robot start, then back beyond the goal, and so on.
- ``ahead``: they start ahead of the robot and walk along +x' (the robot's way) to beyond the
  goal, then back.
- ``random``: random start and 2-3 random waypoints in the area, looped.

Each pedestrian, independently: radius ~ U[radius_min_m, radius_max_m], preferred speed ~
U[speed_min, speed_max], a shape from ``PED_SHAPES``; with ``p_walk_in`` it is a walk-in instead
(starts outside the area in a random direction, appears at ``enter_time_s`` > 0, walks across
the area and back); with ``p_stop_and_go`` it gets 1..``max_pauses`` pauses. Starts never
overlap each other (a ``ped_gap_m`` gap) or the obstacles, and keep ``robot_clearance_m`` of
body clearance from the robot start; pedestrians ignore the robot. Dense crowds that do not
fit spill beyond the area (the placement region grows with the failed draws).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ssw.geometry.shapes import StaticMap
from ssw.scenarios.common import GeneratorError, check_range, choice, integer, uniform
from ssw.scenarios.reachability import polyline_clearance
from ssw.scene import PED_SHAPES, PedestrianSpec, RobotSpec, Scene

SCENARIOS = ("crossing", "towards", "ahead", "random")


@dataclass(frozen=True)
class CrowdConfig:
    """Configuration of the ``crowd`` generator (also the crowd part of ``combined``)."""

    scenario: Literal["crossing", "towards", "ahead", "random", "any"] = "any"
    """Which of the paper's scenarios; "any" draws one uniformly per scene."""
    n_pedestrians: int = 8
    """Number of pedestrians N (the paper uses 4, 8 and 12)."""
    area_size_m: float = 5.0
    """Side of the square crowd area the robot crosses [m]."""
    goal_min_m: float = 3.0
    """Smallest start-goal distance [m]."""
    goal_max_m: float = 6.0
    """Largest start-goal distance [m]."""
    lateral_offset_m: float = 0.5
    """The robot's path is offset from the area centre by U(-this, this) [m]."""
    heading_noise_rad: float = 0.5
    """Start heading = path direction + U(-noise, noise) [rad] (pi: uniform)."""
    radius_min_m: float = 0.2
    """Smallest pedestrian radius [m]."""
    radius_max_m: float = 0.35
    """Largest pedestrian radius [m]."""
    speed_min: float = 0.5
    """Slowest preferred speed [m/s]."""
    speed_max: float = 1.5
    """Fastest preferred speed [m/s]."""
    p_walk_in: float = 0.25
    """Chance that a pedestrian is a walk-in (enters later from outside the area)."""
    walk_in_time_min_s: float = 0.5
    """Earliest walk-in time [s]."""
    walk_in_time_max_s: float = 10.0
    """Latest walk-in time [s]."""
    walk_in_distance_m: tuple[float, float] = (0.5, 1.5)
    """Walk-ins start this far (min, max) outside the area's edge [m]."""
    walk_in_clear_m: float = 0.5
    """Gap between a walk-in's start and every other pedestrian's route [m] (ORCA detours
    included), so that it does not appear on top of someone."""
    p_stop_and_go: float = 0.3
    """Chance that a pedestrian pauses now and then."""
    max_pauses: int = 3
    """Most pauses of a stop-and-go pedestrian."""
    pause_min_s: float = 0.5
    """Shortest pause [s]."""
    pause_max_s: float = 3.0
    """Longest pause [s]."""
    lane_jitter_m: float = 0.3
    """Waypoints are jittered across the walking direction by up to this [m]."""
    turn_beyond_m: float = 1.0
    """towards/ahead pedestrians turn this far beyond the robot start / goal [m]."""
    robot_clearance_m: float = 1.0
    """Pedestrian starts keep this body clearance (centre distance - radius) from the robot start [m]."""
    ped_gap_m: float = 0.1
    """Smallest gap between two pedestrians' start discs, and to obstacles [m]."""
    margin_m: float = 1.0
    """The bounds are the placement region grown by this [m]."""
    height_min_m: float = 1.5
    """Shortest pedestrian [m]."""
    height_max_m: float = 1.9
    """Tallest pedestrian [m]."""
    place_tries: int = 400
    """Draws per pedestrian before the scene is drawn again."""
    time_limit_s: float = 25.0
    """Episode time limit [s]."""
    dt: float = 0.05
    """Control step [s]."""
    max_tries: int = 50
    """Scenes drawn before giving up (GeneratorError)."""

    def check(self) -> None:
        if self.n_pedestrians < 0:
            raise ValueError(f"n_pedestrians: must be >= 0, got {self.n_pedestrians}")
        check_range("goal_m", self.goal_min_m, self.goal_max_m, ge=0.0)
        check_range("radius_m", self.radius_min_m, self.radius_max_m, ge=1e-3)
        check_range("speed", self.speed_min, self.speed_max, ge=0.0)
        check_range("walk_in_time_s", self.walk_in_time_min_s, self.walk_in_time_max_s, ge=1e-3)
        check_range("walk_in_distance_m", *self.walk_in_distance_m, ge=0.0)
        check_range("pause_s", self.pause_min_s, self.pause_max_s, ge=0.0)
        check_range("height_m", self.height_min_m, self.height_max_m, ge=1e-3)
        if self.max_pauses < 1:
            raise ValueError("max_pauses: must be >= 1")


@dataclass(frozen=True)
class PathFrame:
    """The robot path's frame: world = centre + x' * u + y' * n."""

    center: tuple[float, float]
    phi: float  # path direction [rad]
    half_dist: float  # d / 2 [m]
    offset: float  # lateral offset o [m]

    def world(self, xp: float, yp: float) -> tuple[float, float]:
        c, s = math.cos(self.phi), math.sin(self.phi)
        return (self.center[0] + xp * c - yp * s, self.center[1] + xp * s + yp * c)

    @property
    def start(self) -> tuple[float, float]:
        return self.world(-self.half_dist, self.offset)

    @property
    def goal(self) -> tuple[float, float]:
        return self.world(self.half_dist, self.offset)


def robot_frame(cfg: CrowdConfig, rng: np.random.Generator) -> tuple[PathFrame, RobotSpec]:
    """Draw the robot's path across the area (centred on the origin)."""
    phi = uniform(rng, -math.pi, math.pi)
    frame = PathFrame(
        center=(0.0, 0.0),
        phi=phi,
        half_dist=0.5 * uniform(rng, cfg.goal_min_m, cfg.goal_max_m),
        offset=uniform(rng, -cfg.lateral_offset_m, cfg.lateral_offset_m),
    )
    heading = phi + uniform(rng, -cfg.heading_noise_rad, cfg.heading_noise_rad)
    heading = float(math.atan2(math.sin(heading), math.cos(heading)))
    return frame, RobotSpec(start=(*frame.start, heading), goal=frame.goal)


def spill_half(cfg: CrowdConfig) -> float:
    """Half-size [m] of the region that starts may spill into after failed draws.

    Half a metre beyond the area, or more for crowds too dense for it (about 1.6 m^2 per
    pedestrian, where random sequential placement of 0.35 m discs starts to jam).
    """
    return max(0.5 * cfg.area_size_m, 0.5 * math.sqrt(cfg.n_pedestrians * 1.6)) + 0.5


def crowd_bounds(cfg: CrowdConfig) -> tuple[float, float, float, float]:
    """Bounds centred on the area: spill region (and walk-in starts) + ``margin_m``."""
    reach = spill_half(cfg)
    if cfg.p_walk_in > 0:  # corners of the walk-in ring
        reach = max(reach, math.sqrt(2.0) * (reach + cfg.walk_in_distance_m[1]))
    b = reach + cfg.margin_m
    return (-b, -b, b, b)


def _pauses(cfg: CrowdConfig, rng: np.random.Generator) -> tuple[tuple[float, float], ...]:
    if not rng.random() < cfg.p_stop_and_go:
        return ()
    n = integer(rng, 1, cfg.max_pauses)
    iv = [
        (uniform(rng, 0.0, cfg.time_limit_s), uniform(rng, cfg.pause_min_s, cfg.pause_max_s))
        for _ in range(n)
    ]
    return tuple(sorted(iv))


def _route(
    cfg: CrowdConfig,
    rng: np.random.Generator,
    frame: PathFrame,
    scenario: str,
    walk_in: bool,
    s: float,
) -> tuple[tuple[float, float], list[tuple[float, float]]]:
    """(start, waypoints) in the path frame; ``s`` >= half-area scales the start region."""
    h = 0.5 * cfg.area_size_m
    j = cfg.lane_jitter_m
    if walk_in:
        psi = uniform(rng, -math.pi, math.pi)
        # on the square ring ``distance`` outside the area's edge (further out when spilling)
        out = s + uniform(rng, *cfg.walk_in_distance_m)
        rho = out / max(abs(math.cos(psi)), abs(math.sin(psi)))
        start = (rho * math.cos(psi), rho * math.sin(psi))
        back = psi + math.pi + uniform(rng, -0.25 * math.pi, 0.25 * math.pi)
        far = ((h + 0.5) * math.cos(back), (h + 0.5) * math.sin(back))
        return start, [far, start]
    if scenario == "crossing":
        xp, yp = uniform(rng, -s, s), uniform(rng, -s, s)
        side = 1.0 if rng.random() < 0.5 else -1.0
        edge = max(h, abs(yp)) + 0.5
        return (xp, yp), [(xp, side * edge), (xp + uniform(rng, -j, j), -side * edge)]
    if scenario in ("towards", "ahead"):
        x_lo = -frame.half_dist + 1.0  # ahead of the robot start
        xp, yp = uniform(rng, x_lo, max(x_lo, s)), uniform(rng, -s, s)
        far = max(h, frame.half_dist) + cfg.turn_beyond_m
        beyond = max(far, xp + 1.0)  # a start spilled past the turning point walks on first
        ends = [-far, beyond] if scenario == "towards" else [beyond, -far]
        return (xp, yp), [(ends[0], yp), (ends[1], yp + uniform(rng, -j, j))]
    # random: a start and 2-3 waypoints in the area, consecutive ones (and the loop's
    # closing leg) >= 1.5 m apart
    start = (uniform(rng, -s, s), uniform(rng, -s, s))
    pts: list[tuple[float, float]] = []
    n = integer(rng, 2, 3)
    for k in range(n):
        near = [pts[-1] if pts else start] + ([pts[0]] if k == n - 1 else [])
        for _ in range(100):
            q = (uniform(rng, -h, h), uniform(rng, -h, h))
            if all(math.dist(q, p) >= 1.5 for p in near):
                break
        pts.append(q)
    return start, pts


def _route_segments(
    start: Sequence[float], waypoints: Sequence[Sequence[float]]
) -> list[tuple[float, float, float, float]]:
    """Segments (x0, y0, x1, y1) of a looping route: start -> w0 -> ... -> w_last -> w0."""
    pts = [tuple(start), *map(tuple, waypoints), tuple(waypoints[0])]
    return [(a[0], a[1], b[0], b[1]) for a, b in zip(pts[:-1], pts[1:], strict=True)]


def _point_segments_distance(
    p: Sequence[float], segs: list[tuple[float, float, float, float]]
) -> float:
    """Distance [m] from a point to the nearest of some segments (plain Python: few segments)."""
    px, py = p[0], p[1]
    best = math.inf
    for ax, ay, bx, by in segs:
        ex, ey = bx - ax, by - ay
        den = ex * ex + ey * ey
        t = 0.0 if den <= 0.0 else min(1.0, max(0.0, ((px - ax) * ex + (py - ay) * ey) / den))
        best = min(best, math.hypot(px - ax - t * ex, py - ay - t * ey))
    return best


def sample_pedestrians(
    cfg: CrowdConfig,
    rng: np.random.Generator,
    frame: PathFrame,
    robot: RobotSpec,
    scenario: str,
    static_map: StaticMap | None = None,
    bounds: Sequence[float] | None = None,
) -> list[PedestrianSpec] | None:
    """N pedestrians for ``scenario`` (see the module doc); None if one found no place.

    With ``static_map``, starts and waypoints keep ``radius + ped_gap_m`` from the obstacles;
    with ``bounds``, they stay inside them by the same amount.
    """
    h = 0.5 * cfg.area_size_m
    s_max = spill_half(cfg)
    peds: list[PedestrianSpec] = []
    starts: list[tuple[float, float, float]] = []  # x, y, r of the placed starts
    routes: list[tuple[list, float]] = []  # (segments, r) of the placed routes
    spawns: list[tuple[float, float, float]] = []  # x, y, r of the placed walk-in starts

    has_obstacles = static_map is not None and (
        len(static_map.circles) > 0 or len(static_map.polygons) > 0
    )

    def clear(pts: list[tuple[float, float]], r: float) -> bool:
        """Route (start, waypoints, back to the first) inside the bounds and, with obstacles,
        its every leg clear of them by r + gap: ORCA walks straight legs and has no planner,
        so a leg through an obstacle would leave the pedestrian stuck behind it."""
        need = r + cfg.ped_gap_m
        if bounds is not None:
            x0, y0, x1, y1 = bounds
            for x, y in pts:
                if not (x0 + need <= x <= x1 - need and y0 + need <= y <= y1 - need):
                    return False
        if not has_obstacles:
            return True
        v = np.asarray([*pts, pts[1]] if len(pts) > 2 else pts, dtype=float)
        return polyline_clearance(static_map, v) >= need

    for _ in range(cfg.n_pedestrians):
        r = uniform(rng, cfg.radius_min_m, cfg.radius_max_m)
        walk_in = bool(rng.random() < cfg.p_walk_in)
        for k in range(cfg.place_tries):
            s = h + (s_max - h) * min(1.0, k / (0.5 * cfg.place_tries))
            st_p, wps_p = _route(cfg, rng, frame, scenario, walk_in, s)
            st = frame.world(*st_p)
            wps = [frame.world(*w) for w in wps_p]
            if math.dist(st, robot.start[:2]) < cfg.robot_clearance_m + r:
                continue
            if any(math.dist(st, (x, y)) < r + rr + cfg.ped_gap_m for x, y, rr in starts):
                continue
            # A walk-in appears at its start later: nobody's route may pass there (and a new
            # route may not pass through an earlier walk-in's start). Best effort: dense
            # crowds leave no such spot, so the second half of the draws skips this.
            segs = _route_segments(st, wps)
            if k < cfg.place_tries // 2:
                g = cfg.walk_in_clear_m
                if walk_in and any(
                    _point_segments_distance(st, sg) < r + rr + g for sg, rr in routes
                ):
                    continue
                if any(_point_segments_distance((x, y), segs) < r + rr + g for x, y, rr in spawns):
                    continue
            if clear([st, *wps], r):
                break
        else:
            return None
        starts.append((st[0], st[1], r))
        routes.append((segs, r))
        if walk_in:
            spawns.append((st[0], st[1], r))
        enter = uniform(rng, cfg.walk_in_time_min_s, cfg.walk_in_time_max_s) if walk_in else 0.0
        peds.append(
            PedestrianSpec(
                start=st,
                waypoints=tuple(wps),
                radius=r,
                pref_speed=uniform(rng, cfg.speed_min, cfg.speed_max),
                shape=choice(rng, PED_SHAPES),
                height=uniform(rng, cfg.height_min_m, cfg.height_max_m),
                loop=True,
                enter_time_s=enter,
                pauses=_pauses(cfg, rng),
            )
        )
    return peds


def draw_scenario(cfg: CrowdConfig, rng: np.random.Generator) -> str:
    return choice(rng, SCENARIOS) if cfg.scenario == "any" else cfg.scenario


def generate(cfg: CrowdConfig, rng: np.random.Generator) -> Scene:
    """N pedestrians in one of the paper's four scenarios (see the module doc)."""
    cfg.check()
    scenario = draw_scenario(cfg, rng)
    bounds = crowd_bounds(cfg)
    for _ in range(cfg.max_tries):
        frame, robot = robot_frame(cfg, rng)
        peds = sample_pedestrians(cfg, rng, frame, robot, scenario, bounds=bounds)
        if peds is None:
            continue
        return Scene(
            robot=robot,
            pedestrians=tuple(peds),
            bounds=bounds,
            dt=cfg.dt,
            time_limit_s=cfg.time_limit_s,
            name=f"crowd-{scenario}-{cfg.n_pedestrians}",
        )
    raise GeneratorError(
        f"crowd: could not place {cfg.n_pedestrians} pedestrians in {cfg.max_tries} tries"
    )
