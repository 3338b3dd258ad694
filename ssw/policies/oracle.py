"""A clairvoyant planner: what a policy that knew the pedestrians' future could achieve.

Not a method of the paper and not deployable: a reference for how hard a scenario is. The
pedestrians of ssw ignore the robot (DESIGN.md §5), so their whole future is a function of the
scene alone; at ``reset`` this policy runs its own copy of the scene's ORCA crowd over the
episode (the same ``ssw.crowd.Crowd``, stepped per laser frame as ``ssw.sim2d`` does) and
stores every pedestrian's position. At each control step it then searches the robot's commands
over a receding horizon against those exact future positions and the static obstacles:

- controls: v in {0, 0.5, ..., max_v} (never backwards: the paper's action space has v >= 0;
  ``reverse_mps`` > 0 adds -reverse_mps and -reverse_mps / 2, to study that choice)
  x omega in a symmetric set up to max_w; each child follows the 2D sim's kinematics (the
  acceleration limits and the exact arc of ``ssw.sim2d.kinematics``). ``action_space="paper"``
  keeps only the commands the paper's action mapping can express (see ``paper_expressible``:
  no turn on the spot, 2 m/s only at turn rates of 0.72-0.85 rad/s) and adds the box corner's
  full-speed command: what an actor with the paper's output could achieve with perfect foresight
  (registered as ``oracle-paper``);
- a child is kept only if its footprint keeps ``hard_m`` from every active pedestrian's
  bounding circle at both laser frames of the step (where the 2D sim tests collisions) and
  from the static obstacles (a clearance grid of the scene's obstacles, computed once per
  episode); coming closer than ``margin_m`` adds ``penalty`` x (the shortfall [m] x dt [s])
  to its score (its distance to the goal [m]), summed along the branch;
- beam search: the ``beam`` children of lowest score, plus the ``per_command`` best of
  every first command still alive, survive each depth; a child inside the goal tolerance ends
  the search (the earliest arrival wins); otherwise the first command whose branches stay safe
  longest (up to ``horizon_s``), nearest the goal among those, is sent.

Privileged (needs ``obs["state"]`` for the true pose and the scene at ``reset``). The
pedestrians' future is exact in both worlds (both step the same crowd per laser frame); the
robot's motion model is the 2D sim's, so in the PyBullet world the plan is approximate. A beam search is not
complete, so its success rate is a lower bound on what perfect foresight allows, not the
bound itself.
"""

from __future__ import annotations

import heapq
import math
from typing import Any

import numpy as np
from numba import njit

from ssw.robot import RobotModel, jackal
from ssw.sim2d.collision import static_clearance
from ssw.sim2d.laser import LaserConfig
from ssw.task.action import PAPER_ACTION_LIMIT

#: Laser frames per control step (40 Hz laser, 20 Hz control): where the worlds test collisions.
_FRAMES = LaserConfig().frames_per_step
#: Cells between a grid point and the true position, at most (half a cell's diagonal, 0.7071).
_HALF_DIAG = 0.71


class ClairvoyantPolicy:
    """Receding-horizon beam search over (v, omega) with the pedestrians' exact future."""

    name = "oracle"
    privileged = True

    def __init__(
        self,
        horizon_s: float = 2.0,
        beam: int = 48,
        per_command: int = 2,
        n_v: int = 5,
        omegas: tuple[float, ...] = (-4.0, -2.0, -1.0, 0.0, 1.0, 2.0, 4.0),
        margin_m: float = 0.3,
        penalty: float = 2.0,
        hard_m: float = 0.01,
        grid_m: float = 0.05,
        reverse_mps: float = 0.0,
        action_space: str = "vw",
    ) -> None:
        if action_space not in ("vw", "paper"):
            raise ValueError(
                f"ClairvoyantPolicy: action_space must be 'vw' or 'paper', got {action_space!r}"
            )
        if (
            horizon_s <= 0
            or beam < 1
            or per_command < 0
            or n_v < 2
            or margin_m < 0
            or grid_m <= 0
            or reverse_mps < 0
        ):
            raise ValueError(
                f"ClairvoyantPolicy: bad settings horizon_s={horizon_s}, beam={beam}, "
                f"per_command={per_command}, n_v={n_v}, margin_m={margin_m}, grid_m={grid_m}, "
                f"reverse_mps={reverse_mps}"
            )
        self.horizon_s = float(horizon_s)
        self.beam = int(beam)
        self.per_command = int(per_command)
        self.n_v = int(n_v)
        self.omegas = tuple(float(w) for w in omegas)
        self.margin_m = float(margin_m)
        self.penalty = float(penalty)
        self.hard_m = float(hard_m)
        self.grid_m = float(grid_m)
        self.reverse_mps = float(reverse_mps)
        self.action_space = action_space
        self._scene = None

    # ------------------------------------------------------------------ episode
    def reset(self, scene_info: dict[str, Any]) -> None:
        from ssw.crowd import Crowd

        scene = scene_info["scene"]
        robot: RobotModel = scene_info.get("robot") or jackal()
        self.robot = robot
        self.dt = float(scene_info.get("dt", scene.dt))
        self.goal = np.asarray(scene.robot.goal, dtype=float)
        self.goal_tol = float(scene.goal_tolerance_m)
        self.r = float(robot.radius_m)
        self._scene = scene
        n_steps = (
            int(math.ceil(scene.time_limit_s / self.dt))
            + 10
            + int(math.ceil(self.horizon_s / self.dt))
        )
        n = len(scene.pedestrians)
        # frames f = 0 .. _FRAMES * n_steps: f = _FRAMES * k is the end of control step k.
        self.ped_pos = np.zeros((_FRAMES * n_steps + 1, n, 2))
        self.ped_act = np.zeros((_FRAMES * n_steps + 1, n), dtype=bool)
        self.ped_rad = np.array([p.radius for p in scene.pedestrians], dtype=float)
        if n:
            crowd = Crowd(scene)
            self.ped_pos[0], self.ped_act[0] = crowd.positions, crowd.active
            for f in range(1, len(self.ped_pos)):
                crowd.step(self.dt / _FRAMES)
                self.ped_pos[f], self.ped_act[f] = crowd.positions, crowd.active
        self._static_grid(scene)
        speeds = list(np.linspace(0.0, robot.max_v, self.n_v))
        if self.reverse_mps > 0:  # a study of the action space, not the paper's (v >= 0)
            speeds = [-self.reverse_mps, -0.5 * self.reverse_mps, *speeds]
        cmds = [(v, w) for v in speeds for w in self.omegas]
        if self.action_space == "paper":
            # full speed: the corner a = (lim, sqrt(max_v^2 - lim^2)), the least turn it allows
            lim = PAPER_ACTION_LIMIT
            cmds = [c for c in cmds if paper_expressible(*c)]
            if robot.max_v > lim:
                w_c = math.atan2(math.sqrt(min(robot.max_v**2, 2 * lim**2) - lim**2), lim)
                v_c = min(robot.max_v, math.sqrt(2) * lim)
                cmds += [(v_c, w_c), (v_c, -w_c)]
        self._cmd = np.array(cmds, dtype=float)  # (C, 2)

    def _static_grid(self, scene: Any) -> None:
        """Clearance [m] of a robot-sized disc to the obstacles, sampled on a grid."""
        from ssw.geometry.raycast import PackedObstacles
        from ssw.geometry.shapes import StaticMap

        self._grid = np.zeros((0, 0))  # empty: no obstacles
        self._field = None
        self._g0 = np.zeros(2)
        if not scene.obstacles:
            return
        packed = PackedObstacles.from_static_map(StaticMap.from_obstacles(scene.obstacles))
        x0, y0, x1, y1 = scene.bounds
        pad = 1.0
        self._g0 = np.array([x0 - pad, y0 - pad])
        nx = int(math.ceil((x1 - x0 + 2 * pad) / self.grid_m)) + 1
        ny = int(math.ceil((y1 - y0 + 2 * pad) / self.grid_m)) + 1
        g = _clearance_grid(
            self._g0[0],
            self._g0[1],
            self.grid_m,
            nx,
            ny,
            self.r,
            packed.circles,
            packed.poly_verts,
            packed.poly_start,
        )
        self._grid = g
        # Distance to the goal around the obstacles (Dijkstra on the grid's free cells): the
        # beam's score, so that it heads for a gap instead of stalling in front of a wall.
        free = g - _HALF_DIAG * self.grid_m >= self.hard_m + self.margin_m / 2
        gi, gj = (int(v) for v in np.rint((self.goal - self._g0) / self.grid_m))
        if 0 <= gi < nx and 0 <= gj < ny:
            free[gi, gj] = True
            self._field = _grid_dijkstra(free, gi, gj, self.grid_m)

    def _goal_dist(self, xy: np.ndarray, euclid: np.ndarray) -> np.ndarray:
        """Distance [m] to the goal from ``xy`` (n, 2) with straight-line distances ``euclid``:
        around the obstacles where the field knows it (cells cut off from the goal and points
        off the grid: straight-line distance + 100 m)."""
        if self._field is None:
            return euclid
        ij = np.rint((xy - self._g0) / self.grid_m).astype(np.int64)
        nx, ny = self._field.shape
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < nx) & (ij[:, 1] >= 0) & (ij[:, 1] < ny)
        out = euclid + 100.0
        f = self._field[ij[inside, 0], ij[inside, 1]]
        out[inside] = np.where(np.isfinite(f), np.maximum(f, euclid[inside]), out[inside])
        return out

    # ------------------------------------------------------------------ acting
    def act(self, obs: dict[str, Any]) -> np.ndarray:
        if self._scene is None:
            raise RuntimeError("ClairvoyantPolicy.act called before reset")
        st = obs.get("state")
        if st is None:
            raise ValueError(
                "ClairvoyantPolicy is privileged: obs['state'] (a WorldState) is required"
            )
        k0 = int(round(st.t / self.dt))
        x, y, th = (float(v) for v in st.pose)
        v0, w0 = (float(v) for v in st.velocity)
        rb = self.robot
        dv, dw = rb.max_acc_v * self.dt, rb.max_acc_w * self.dt
        # beam state: x, y, th, v, w, first-command index, margin penalty
        S = np.array([[x, y, th, v0, w0, -1.0, 0.0]])
        depth = max(1, int(round(self.horizon_s / self.dt)))
        C = self._cmd
        # per first command: deepest depth a branch of it stayed collision-free, best score there
        deepest = np.full(len(C), -1)
        best = np.full(len(C), np.inf)
        for d in range(depth):
            f0 = min(_FRAMES * (k0 + d), len(self.ped_pos) - 1 - _FRAMES)
            kids, clear = _children(
                S,
                C,
                dv,
                dw,
                self.dt,
                self.ped_pos,
                self.ped_act,
                self.ped_rad,
                self.r,
                f0,
                self._grid,
                self._g0,
                self.grid_m,
            )
            kids[:, 6] += self.dt * np.maximum(0.0, self.margin_m - clear)
            nxt = kids[clear >= self.hard_m]
            if len(nxt) == 0:
                break
            dist = np.hypot(nxt[:, 0] - self.goal[0], nxt[:, 1] - self.goal[1])
            score = self._goal_dist(nxt[:, :2], dist) + self.penalty * nxt[:, 6]
            if dist.min() <= self.goal_tol:
                arrived = np.flatnonzero(dist <= self.goal_tol)
                return C[int(nxt[arrived[np.argmin(score[arrived])], 5])].copy()
            order = np.argsort(score, kind="stable")
            grp = nxt[order, 5].astype(np.int64)
            # The beam: the best scores, plus the best few of every first command still alive
            # (so that a branch that must swerve or wait is not crowded out).
            by_grp = np.argsort(grp, kind="stable")
            g_sorted = grp[by_grp]
            starts = np.flatnonzero(np.r_[True, g_sorted[1:] != g_sorted[:-1]])
            run = np.repeat(starts, np.diff(np.r_[starts, len(g_sorted)]))
            rank = np.empty(len(grp), dtype=np.int64)
            rank[by_grp] = np.arange(len(grp)) - run
            sel = (np.arange(len(order)) < self.beam) | (rank < self.per_command)
            S = nxt[order[sel]]
            # grp follows the scores in order: a command's first entry is its best
            alive, first_at = np.unique(grp, return_index=True)
            deepest[alive] = d
            best[alive] = score[order[first_at]]
        if deepest.max() < 0:  # every command collides within the step: brake hard
            return np.zeros(2)
        cand = np.flatnonzero(deepest == deepest.max())
        return C[int(cand[np.argmin(best[cand])])].copy()


def paper_expressible(v: float, omega: float, lim: float = PAPER_ACTION_LIMIT) -> bool:
    """Whether (v [m/s], omega [rad/s]) is the image of some a in [-lim, lim]^2 under the
    paper's mapping v = |a|, omega = atan2(a_y, a_x) (``ssw.task.action``): v >= 0, abs(omega)
    <= pi, a = v (cos omega, sin omega) inside the box, and v = 0 only with omega = 0."""
    if v < 0 or abs(omega) > math.pi:
        return False
    if v == 0:
        return omega == 0
    eps = 1e-9
    return abs(v * math.cos(omega)) <= lim + eps and abs(v * math.sin(omega)) <= lim + eps


class PaperActionClairvoyantPolicy(ClairvoyantPolicy):
    """The clairvoyant planner restricted to the paper's action mapping (``oracle-paper``).

    A finer command grid than the default's (speeds every 0.25 m/s, turn rates up to 3 rad/s):
    the mapping turns hard only at low speed (v = |a| small, any angle up to pi), which the
    default's 0.5 m/s steps miss; with them this planner timed out in 16 of 200 mapless-large
    scenes, stuck where it had to turn tightly (session 8). With them 15 remain, 12 of them
    at the start in front of an obstacle: the mapping cannot turn on the spot, even with slower
    commands added (eval/reports/oracle/README.md)."""

    name = "oracle-paper"

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("action_space", "paper")
        kwargs.setdefault("n_v", 9)
        kwargs.setdefault("omegas", (-3.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 3.0))
        super().__init__(**kwargs)


@njit(cache=True)
def _grid_dijkstra(free, gi, gj, cell_m):  # pragma: no cover
    """Shortest 8-connected path length [m] from every free cell to cell (gi, gj) (inf: cut
    off), moving only through free cells."""
    nx, ny = free.shape
    dist = np.full((nx, ny), np.inf)
    dist[gi, gj] = 0.0
    heap = [(0.0, gi, gj)]
    diag = math.sqrt(2.0) * cell_m
    while heap:
        d, i, j = heapq.heappop(heap)
        if d > dist[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di == 0 and dj == 0:
                    continue
                a, b = i + di, j + dj
                if a < 0 or a >= nx or b < 0 or b >= ny or not free[a, b]:
                    continue
                nd = d + (diag if di != 0 and dj != 0 else cell_m)
                if nd < dist[a, b]:
                    dist[a, b] = nd
                    heapq.heappush(heap, (nd, a, b))
    return dist


@njit(cache=True)
def _clearance_grid(x0, y0, cell_m, nx, ny, r, circles, poly_verts, poly_start):  # pragma: no cover
    """``static_clearance`` of a disc of radius r at every grid point (x0 + i cell, y0 + j cell)."""
    g = np.empty((nx, ny))
    for i in range(nx):
        for j in range(ny):
            g[i, j] = static_clearance(
                x0 + i * cell_m, y0 + j * cell_m, r, circles, poly_verts, poly_start
            )
    return g


@njit(cache=True)
def _children(
    S, C, dv, dw, dt, ped_pos, ped_act, ped_rad, r, f0, grid, g0, cell_m
):  # pragma: no cover
    """Every (beam node, command) child: its state row (x, y, th, v, w, first command, penalty
    carried over) after one control step of the 2D kinematics, and its clearance [m]: the
    least over the step's laser frames f0 + 1 .. f0 + _FRAMES of the footprint's clearance to
    the active pedestrians and to the obstacles (``grid``; an empty grid: none)."""
    n, m = S.shape[0], C.shape[0]
    kids = np.empty((n * m, 7))
    clear = np.full(n * m, np.inf)
    n_ped = ped_rad.shape[0]
    has_grid = grid.shape[0] > 0
    for a in range(n):
        x, y, th, v0, w0, first, pen = S[a]
        for b in range(m):
            k = a * m + b
            v = v0 + min(max(C[b, 0] - v0, -dv), dv)
            w = w0 + min(max(C[b, 1] - w0, -dw), dw)
            for f in range(1, _FRAMES + 1):
                t = f * dt / _FRAMES
                if abs(w) < 1e-9:
                    px, py, pth = x + v * t * math.cos(th), y + v * t * math.sin(th), th
                else:
                    pth = th + w * t
                    px = x + v / w * (math.sin(pth) - math.sin(th))
                    py = y - v / w * (math.cos(pth) - math.cos(th))
                fr = f0 + f
                c = np.inf
                for q in range(n_ped):
                    if ped_act[fr, q]:
                        dq = math.hypot(px - ped_pos[fr, q, 0], py - ped_pos[fr, q, 1]) - ped_rad[q]
                        if dq < c:
                            c = dq
                c -= r
                if has_grid:
                    i = int(np.rint((px - g0[0]) / cell_m))
                    j = int(np.rint((py - g0[1]) / cell_m))
                    if 0 <= i < grid.shape[0] and 0 <= j < grid.shape[1]:
                        cs = grid[i, j] - _HALF_DIAG * cell_m
                    else:
                        cs = -np.inf
                    if cs < c:
                        c = cs
                if c < clear[k]:
                    clear[k] = c
            kids[k, 0], kids[k, 1], kids[k, 2] = px, py, pth
            kids[k, 3], kids[k, 4] = v, w
            kids[k, 5] = b if first < 0 else first
            kids[k, 6] = pen
    return kids, clear
