"""The ORCA crowd of a Scene (DESIGN.md §5): RVO2 semantics, one numba call per step.

Behaviour (all deterministic; every random choice lives in the Scene):
- Preferred velocity toward the current waypoint at ``min(pref_speed, distance)`` (RVO2's
  examples); max speed = ``pref_speed``, and a preferred velocity above the max speed is
  projected onto the max-speed circle (RVO2's ``linearProgram2``).
- Waypoint switching: within ``OrcaParams.arrival_m`` of the current waypoint a pedestrian
  heads for the next; after the last it starts over (``loop``) or stands still for good.
- Stop-and-go: during a pause (``PedestrianSpec.pauses``, scene time) it stands still.
- Walk-ins: before ``enter_time_s`` it is inactive: at its start, velocity 0, invisible to the
  others; ``active`` turns true at ``enter_time_s``, or, if an active pedestrian then overlaps
  its start, at the end of the first step after which none does (it never appears inside
  another pedestrian; RVO2 has no walk-ins, so this is ours).
- A standing pedestrian (paused, finished, or zero preferred speed) is frozen: velocity exactly
  0, position unchanged. It does not react, so the others take full responsibility for
  avoiding it (line at ``v + u`` instead of RVO2's reciprocal ``v + u/2``).
- Static obstacles: polygon edges (boxes, polygons, thick walls; thin walls as RVO2's 2-vertex
  obstacles) and exact static discs for ``Circle`` obstacles (see ``orca_kernels``).
- Pedestrians ignore the robot.

One ``step(dt)`` = behaviour update at time ``t``, new velocities for all from the current
state, then ``v = v_new, p += v_new * dt`` for all (RVO2 ``doStep``), then ``t += dt``. When two
agents overlap, the time step ``dt`` replaces the time horizon (RVO2).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ssw.crowd import orca_kernels as K
from ssw.geometry.shapes import StaticMap
from ssw.scene import Scene


@dataclass(frozen=True)
class OrcaParams:
    """ORCA parameters shared by all pedestrians (RVO2 names and semantics)."""

    neighbor_dist: float = 10.0
    """[m] agents farther than this are not neighbours."""
    max_neighbors: int = 10
    """the nearest this many agents within ``neighbor_dist`` give ORCA lines."""
    time_horizon: float = 5.0
    """[s] horizon of the agent-agent velocity obstacles."""
    time_horizon_obst: float = 5.0
    """[s] horizon of the static-obstacle velocity obstacles."""
    arrival_m: float = 0.2
    """[m] a waypoint counts as reached within this distance of the pedestrian's centre."""

    def __post_init__(self) -> None:
        for name in ("neighbor_dist", "time_horizon", "time_horizon_obst", "arrival_m"):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, int | float)
                or not np.isfinite(v)
                or v <= 0
            ):
                raise ValueError(f"OrcaParams.{name}: must be a finite number > 0, got {v!r}")
        m = self.max_neighbors
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 0:
            raise ValueError(f"OrcaParams.max_neighbors: must be an integer >= 0, got {m!r}")


def _obstacle_vertices(polygons: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """RVO2 ``addObstacle`` for every polygon -> (obst_f (V, 4), obst_i (V, 3)).

    CCW polygons; a 2-vertex polygon is a segment whose two vertices are both convex.
    """
    rows_f: list[tuple[float, float, float, float]] = []
    rows_i: list[tuple[int, int, int]] = []
    for poly in polygons:
        v = np.asarray(poly, dtype=np.float64)
        n = len(v)
        if n < 2:
            raise ValueError(f"obstacle polygon needs >= 2 vertices, got {n}")
        base = len(rows_f)
        for k in range(n):
            nxt, prv = (k + 1) % n, (k - 1) % n
            d = v[nxt] - v[k]
            norm = float(np.hypot(d[0], d[1]))
            if norm <= 0.0:
                raise ValueError("obstacle polygon has repeated vertices")
            if n == 2:
                convex = True
            else:  # RVO2 leftOf(prev, cur, next) >= 0
                a, b, c = v[prv], v[k], v[nxt]
                convex = (a[0] - c[0]) * (b[1] - a[1]) - (a[1] - c[1]) * (b[0] - a[0]) >= 0.0
            rows_f.append((v[k, 0], v[k, 1], d[0] / norm, d[1] / norm))
            rows_i.append((base + nxt, base + prv, int(convex)))
    obst_f = np.asarray(rows_f, dtype=np.float64).reshape(-1, 4)
    obst_i = np.asarray(rows_i, dtype=np.int64).reshape(-1, 3)
    return obst_f, obst_i


class Crowd:
    """ORCA pedestrians of a Scene.

    Public state (arrays owned by the crowd and updated in place by ``step``; copy to keep):
    ``t`` [s], ``positions`` (N, 2) [m], ``velocities`` (N, 2) [m/s], ``radii`` (N,) [m],
    ``active`` (N,) bool.
    """

    def __init__(self, scene: Scene, params: OrcaParams | None = None) -> None:
        peds = scene.pedestrians
        self._setup(
            starts=[p.start for p in peds],
            waypoints=[p.waypoints for p in peds],
            radii=[p.radius for p in peds],
            pref_speeds=[p.pref_speed for p in peds],
            max_speeds=[p.pref_speed for p in peds],
            loops=[p.loop for p in peds],
            enter_times=[p.enter_time_s for p in peds],
            pauses=[p.pauses for p in peds],
            static_map=StaticMap.from_obstacles(scene.obstacles),
            params=params,
        )

    @classmethod
    def from_arrays(
        cls,
        starts: np.ndarray,
        goals: np.ndarray,
        radii: float | np.ndarray = 0.3,
        pref_speeds: float | np.ndarray = 1.0,
        *,
        max_speeds: float | np.ndarray | None = None,
        static_map: StaticMap | None = None,
        params: OrcaParams | None = None,
    ) -> Crowd:
        """A crowd without a Scene: agent i walks from ``starts[i]`` to ``goals[i]`` and stands.

        ``max_speeds`` defaults to ``pref_speeds``; set it lower to have preferred velocities
        above the max speed (projected onto the max-speed circle).
        """
        starts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
        goals = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
        n = len(starts)
        if goals.shape != (n, 2):
            raise ValueError(f"goals must be ({n}, 2), got {goals.shape}")
        pref = np.broadcast_to(np.asarray(pref_speeds, dtype=np.float64), (n,))
        vmax = pref if max_speeds is None else np.asarray(max_speeds, dtype=np.float64)
        self = cls.__new__(cls)
        self._setup(
            starts=starts,
            waypoints=[(tuple(g),) for g in goals],
            radii=np.broadcast_to(np.asarray(radii, dtype=np.float64), (n,)),
            pref_speeds=pref,
            max_speeds=np.broadcast_to(vmax, (n,)),
            loops=[False] * n,
            enter_times=[0.0] * n,
            pauses=[()] * n,
            static_map=static_map if static_map is not None else StaticMap.from_obstacles(()),
            params=params,
        )
        return self

    # ------------------------------------------------------------------ set-up
    def _setup(
        self,
        *,
        starts: Sequence,
        waypoints: Sequence[Sequence],
        radii: Sequence,
        pref_speeds: Sequence,
        max_speeds: Sequence,
        loops: Sequence[bool],
        enter_times: Sequence[float],
        pauses: Sequence[Sequence],
        static_map: StaticMap,
        params: OrcaParams | None,
    ) -> None:
        self.params = params if params is not None else OrcaParams()
        n = len(starts)
        self.n = n
        self._starts = np.asarray(starts, dtype=np.float64).reshape(n, 2).copy()
        self.radii = np.array(radii, dtype=np.float64).reshape(n)
        if np.any(~np.isfinite(self.radii)) or np.any(self.radii <= 0):
            raise ValueError("pedestrian radii must be finite and > 0")

        agent_f = np.zeros((n, 7), dtype=np.float64)
        agent_f[:, K.MAX_SPEED] = np.asarray(max_speeds, dtype=np.float64).reshape(n)
        agent_f[:, K.PREF_SPEED] = np.asarray(pref_speeds, dtype=np.float64).reshape(n)
        agent_f[:, K.ENTER_TIME] = np.asarray(enter_times, dtype=np.float64).reshape(n)
        if np.any(~np.isfinite(agent_f)) or np.any(agent_f < 0):
            raise ValueError("pedestrian speeds and enter times must be finite and >= 0")
        self._agent_f = agent_f
        self._enter0 = agent_f[:, K.ENTER_TIME].copy()  # crowd_step delays blocked walk-ins

        agent_i = np.zeros((n, 8), dtype=np.int64)
        wp_rows: list[Sequence[float]] = []
        pause_rows: list[tuple[float, float]] = []
        pause_first = []
        for i in range(n):
            if len(waypoints[i]) == 0:
                raise ValueError(f"pedestrian {i} has no waypoints")
            agent_i[i, K.WP_START] = len(wp_rows)
            agent_i[i, K.WP_COUNT] = len(waypoints[i])
            wp_rows.extend(waypoints[i])
            agent_i[i, K.LOOP] = int(bool(loops[i]))
            pause_first.append(len(pause_rows))
            agent_i[i, K.PAUSE_COUNT] = len(pauses[i])
            pause_rows.extend((float(t0), float(t0) + float(dur)) for t0, dur in pauses[i])
        agent_i[:, K.PAUSE_START] = np.asarray(pause_first, dtype=np.int64) + len(wp_rows)
        self._agent_i0 = agent_i
        self._agent_i = agent_i.copy()
        self._route = np.asarray(wp_rows + pause_rows, dtype=np.float64).reshape(-1, 2)
        if not np.all(np.isfinite(self._route)):
            raise ValueError("waypoints and pauses must be finite")

        self.static_map = static_map
        self._obst_f, self._obst_i = _obstacle_vertices(static_map.polygons)
        self._discs = np.ascontiguousarray(static_map.circles, dtype=np.float64).reshape(-1, 3)

        p = self.params
        self._sim = np.zeros(8, dtype=np.float64)
        self._sim[K.SIM_NEIGHBOR_DIST] = p.neighbor_dist
        self._sim[K.SIM_MAX_NEIGHBORS] = p.max_neighbors
        self._sim[K.SIM_TAU] = p.time_horizon
        self._sim[K.SIM_TAU_OBST] = p.time_horizon_obst
        self._sim[K.SIM_ARRIVAL] = p.arrival_m

        n_work, n_iwork, n_nodes, n_lines = K.scratch_sizes(
            n, int(p.max_neighbors), len(self._obst_f), len(self._discs)
        )
        self._work = np.zeros(n_work, dtype=np.float64)
        self._iwork = np.zeros(n_iwork, dtype=np.int64)
        self._tree_i = np.zeros((n_nodes, 4), dtype=np.int64)
        self._tree_f = np.zeros((n_nodes, 4), dtype=np.float64)
        self._lines = np.zeros((2, n_lines, 4), dtype=np.float64)
        # RVO2's persistent agent order of the kd-tree lives in iwork; reset() restarts it.
        off = K.order_offset(int(p.max_neighbors), len(self._obst_f), len(self._discs))
        self._order = self._iwork[off : off + n]

        self.positions = np.zeros((n, 2), dtype=np.float64)
        self.velocities = np.zeros((n, 2), dtype=np.float64)
        self.active = np.zeros(n, dtype=np.bool_)
        self.reset()

    # ------------------------------------------------------------------ API
    @property
    def t(self) -> float:
        """Simulated time since reset [s]."""
        return float(self._sim[K.SIM_T])

    @property
    def standing(self) -> np.ndarray:
        """(N,) bool: frozen during the last step (paused, finished or zero speed)."""
        return self._agent_i[:, K.STATUS] == K.STANDING

    @property
    def finished(self) -> np.ndarray:
        """(N,) bool: reached the last waypoint of a non-looping route."""
        return self._agent_i[:, K.FINISHED] != 0

    @property
    def waypoint_index(self) -> np.ndarray:
        """(N,) index of each pedestrian's current waypoint in its route."""
        return self._agent_i[:, K.WP_INDEX].copy()

    def reset(self) -> None:
        """Back to t = 0: positions = starts, velocities 0, first waypoints."""
        self._sim[K.SIM_T] = 0.0
        self.positions[:] = self._starts
        self.velocities[:] = 0.0
        self._agent_i[:] = self._agent_i0
        self._agent_f[:, K.ENTER_TIME] = self._enter0
        self._order[:] = np.arange(self.n)
        self.active[:] = self._agent_f[:, K.ENTER_TIME] <= K.TIME_EPS

    def step(self, dt: float) -> None:
        """Advance ``dt`` seconds (one RVO2 ``doStep``, behaviour included; one numba call)."""
        if not dt > 0.0:
            raise ValueError(f"Crowd.step: dt must be > 0, got {dt!r}")
        K.crowd_step(
            dt,
            self.positions,
            self.velocities,
            self.radii,
            self.active,
            self._agent_f,
            self._agent_i,
            self._route,
            self._obst_f,
            self._obst_i,
            self._discs,
            self._sim,
            self._work,
            self._iwork,
            self._tree_i,
            self._tree_f,
            self._lines,
        )
