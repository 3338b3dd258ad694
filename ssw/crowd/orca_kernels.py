"""numba kernels of the ORCA crowd: a line-by-line port of RVO2's ``Agent.cpp`` (van den Berg et al.).

Ported: ``Agent::computeNewVelocity`` (obstacle ORCA lines, then agent lines at ``v + u/2``),
``linearProgram1/2/3`` (2D LP with the fallback that keeps obstacle lines hard and minimises the
largest violation of the agent lines), ``insertAgentNeighbor`` / ``insertObstacleNeighbor``
(bounded insertion sorts), the agent kd-tree (``buildAgentTree``, ``queryAgentTreeRecursive``)
and the obstacle-side test of ``KdTree::queryObstacleTreeRecursive``. With the same arithmetic
(RVO2 in double precision, ``Vector2 / s`` as a division), trajectories agree bit for bit.

Differences from the C++ library, all deliberate:
- float64 throughout (RVO2 uses float); fastmath off.
- Obstacle edges are found by brute force over all edges (the same edges as RVO2's obstacle
  kd-tree, nearest first) and never split (RVO2's obstacle tree splits edges that cross a
  splitting line; that is an artefact of its data structure, not of ORCA).
- Static discs (``Circle`` obstacles) are handled exactly: the velocity obstacle of a static disc
  of radius R for an agent of radius r is that of an agent of radius r + R standing still, cut
  off at ``time_horizon_obst``; the agent takes full responsibility (line point ``v + u``). On
  contact the line is RVO2's vertex-collision line (do not move deeper). Disc lines follow the
  polygon lines and are hard constraints like them.
- Non-reciprocating neighbours: a pedestrian that is standing (paused, finished, or with zero
  speed) does not react, so the others take full responsibility for it (``v + u``, not
  ``v + u/2``).
- Degenerate cases that make RVO2 divide by zero (two centres or a centre and a vertex exactly
  coincident) get a deterministic fallback instead of NaNs.

Array layouts (built by ``ssw.crowd.crowd``):
- ``agent_f`` (N, 7) float64: max speed [m/s], preferred speed [m/s], enter time [s], then
  per-step scratch: preferred velocity (x, y) and new velocity (x, y) [m/s].
- ``agent_i`` (N, 8) int64: first waypoint row, waypoint count, current waypoint, loop flag,
  finished flag, first pause row, pause count, status (``INACTIVE`` / ``MOVING`` /
  ``STANDING`` during the last step).
- ``route`` (W + P, 2): waypoints [m], then pauses as (start, end) [s] in scene time.
- ``obst_f`` (V, 4): vertex point x, y [m] and unit direction to the next vertex;
  ``obst_i`` (V, 3): next vertex, previous vertex, convex flag.
- ``discs`` (M, 3): cx, cy, radius [m].
- ``sim`` (8,): t [s], neighbor_dist [m], max_neighbors, time_horizon [s], time_horizon_obst [s],
  arrival distance [m], unused, unused.
- scratch (sizes from ``scratch_sizes``): ``work`` floats and ``iwork`` ints (sort keys and
  indices, RVO2's persistent agent order, kd-tree stacks), ``tree_i`` / ``tree_f`` (2N, 4)
  kd-tree nodes, ``lines`` (2, L, 4) ORCA lines and LP3's projected lines (point, direction).

Agent neighbours come from a port of RVO2's agent kd-tree (leaf size 10, rebuilt every step
over the visible agents, persistent permutation), so the neighbour lists match RVO2's,
tie order included.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

RVO_EPSILON = 0.00001  # RVO2's epsilon for "parallel" lines and covered obstacles
TIME_EPS = 1e-9  # [s] slack on enter / pause times so that sums of dt hit them reliably

INACTIVE = 0  # not yet walked in: not moving, invisible to the others
MOVING = 1  # computes an ORCA velocity, reciprocates
STANDING = 2  # paused, finished or zero speed: frozen; others take full responsibility

MAX_LEAF_SIZE = 10  # RVO2's agent kd-tree leaf size

# agent_i columns
WP_START, WP_COUNT, WP_INDEX, LOOP, FINISHED, PAUSE_START, PAUSE_COUNT, STATUS = range(8)
# agent_f columns
MAX_SPEED, PREF_SPEED, ENTER_TIME, PREF_VX, PREF_VY, NEW_VX, NEW_VY = range(7)
# sim entries
SIM_T, SIM_NEIGHBOR_DIST, SIM_MAX_NEIGHBORS, SIM_TAU, SIM_TAU_OBST, SIM_ARRIVAL = range(6)


# --------------------------------------------------------------------------- linear programs


@njit(cache=True)
def linear_program1(lines, line_no, radius, opt_x, opt_y, direction_opt):
    """RVO2 ``linearProgram1``: optimum on line ``line_no`` subject to lines ``< line_no``.

    Returns (feasible, x, y).
    """
    px = lines[line_no, 0]
    py = lines[line_no, 1]
    dx = lines[line_no, 2]
    dy = lines[line_no, 3]
    dot = px * dx + py * dy
    discriminant = dot * dot + radius * radius - (px * px + py * py)
    if discriminant < 0.0:
        return False, 0.0, 0.0  # max-speed circle fully invalidates this line
    sqrt_disc = math.sqrt(discriminant)
    t_left = -dot - sqrt_disc
    t_right = -dot + sqrt_disc
    for i in range(line_no):
        qx = lines[i, 0]
        qy = lines[i, 1]
        ex = lines[i, 2]
        ey = lines[i, 3]
        denominator = dx * ey - dy * ex
        numerator = ex * (py - qy) - ey * (px - qx)
        if abs(denominator) <= RVO_EPSILON:
            if numerator < 0.0:
                return False, 0.0, 0.0  # (almost) parallel and this line is fully invalid
            continue
        t = numerator / denominator
        if denominator >= 0.0:
            t_right = min(t_right, t)  # line i bounds line_no on the right
        else:
            t_left = max(t_left, t)  # line i bounds line_no on the left
        if t_left > t_right:
            return False, 0.0, 0.0
    if direction_opt:
        if opt_x * dx + opt_y * dy > 0.0:
            return True, px + t_right * dx, py + t_right * dy
        return True, px + t_left * dx, py + t_left * dy
    t = dx * (opt_x - px) + dy * (opt_y - py)
    if t < t_left:
        t = t_left
    elif t > t_right:
        t = t_right
    return True, px + t * dx, py + t * dy


@njit(cache=True)
def linear_program2(lines, n_lines, radius, opt_x, opt_y, direction_opt):
    """RVO2 ``linearProgram2``: closest point to opt (or furthest along it) satisfying all lines.

    Returns (index of the first line that failed, or n_lines on success; x; y).
    """
    if direction_opt:
        rx = opt_x * radius  # opt is a unit direction here
        ry = opt_y * radius
    elif opt_x * opt_x + opt_y * opt_y > radius * radius:
        norm = math.sqrt(opt_x * opt_x + opt_y * opt_y)
        rx = opt_x / norm * radius  # project onto the max-speed circle
        ry = opt_y / norm * radius
    else:
        rx = opt_x
        ry = opt_y
    for i in range(n_lines):
        dx = lines[i, 2]
        dy = lines[i, 3]
        if dx * (lines[i, 1] - ry) - dy * (lines[i, 0] - rx) > 0.0:
            ok, nx, ny = linear_program1(lines, i, radius, opt_x, opt_y, direction_opt)
            if not ok:
                return i, rx, ry
            rx = nx
            ry = ny
    return n_lines, rx, ry


@njit(cache=True)
def linear_program3(lines, n_lines, n_obst, begin_line, radius, rx, ry, proj):
    """RVO2 ``linearProgram3``: obstacle lines hard, minimise the largest agent-line violation.

    ``proj`` is a scratch line buffer at least ``n_lines`` long. Returns (x, y).
    """
    distance = 0.0
    for i in range(begin_line, n_lines):
        pix = lines[i, 0]
        piy = lines[i, 1]
        dix = lines[i, 2]
        diy = lines[i, 3]
        if dix * (piy - ry) - diy * (pix - rx) > distance:
            for k in range(n_obst):
                proj[k, 0] = lines[k, 0]
                proj[k, 1] = lines[k, 1]
                proj[k, 2] = lines[k, 2]
                proj[k, 3] = lines[k, 3]
            m = n_obst
            for j in range(n_obst, i):
                pjx = lines[j, 0]
                pjy = lines[j, 1]
                djx = lines[j, 2]
                djy = lines[j, 3]
                determinant = dix * djy - diy * djx
                if abs(determinant) <= RVO_EPSILON:
                    if dix * djx + diy * djy > 0.0:
                        continue  # parallel, same direction
                    ptx = 0.5 * (pix + pjx)  # parallel, opposite directions
                    pty = 0.5 * (piy + pjy)
                else:
                    s = (djx * (piy - pjy) - djy * (pix - pjx)) / determinant
                    ptx = pix + s * dix
                    pty = piy + s * diy
                ux = djx - dix
                uy = djy - diy
                un = math.sqrt(ux * ux + uy * uy)
                proj[m, 0] = ptx
                proj[m, 1] = pty
                proj[m, 2] = ux / un
                proj[m, 3] = uy / un
                m += 1
            fail, nx, ny = linear_program2(proj, m, radius, -diy, dix, True)
            if fail >= m:  # else: float round-off; keep the current result (as RVO2)
                rx = nx
                ry = ny
            distance = dix * (piy - ry) - diy * (pix - rx)
    return rx, ry


# --------------------------------------------------------------------------- ORCA lines


@njit(cache=True)
def edge_orca_line(
    p1x, p1y, u1x, u1y, c1, p2x, p2y, u2x, u2y, c2, upx, upy, pos_x, pos_y, vel_x, vel_y,
    radius, inv_tau,
):  # fmt: skip
    """The ORCA line of one obstacle edge, as RVO2 (the obstacle loop body of
    ``Agent::computeNewVelocity`` after its "already covered" test).

    Edge from vertex 1 (point p1, unit direction u1 to the next vertex, convex flag c1) to
    vertex 2 (p2, u2, c2); up = unit direction of the vertex before vertex 1. Returns (valid,
    point x, point y, direction x, direction y); scalars only (numba reference-counts arrays
    passed to functions, which costs more than this maths in the hot loop).
    """
    rel1x = p1x - pos_x
    rel1y = p1y - pos_y
    rel2x = p2x - pos_x
    rel2y = p2y - pos_y
    dist_sq1 = rel1x * rel1x + rel1y * rel1y
    dist_sq2 = rel2x * rel2x + rel2y * rel2y
    radius_sq = radius * radius
    obx = p2x - p1x
    oby = p2y - p1y
    s = (-rel1x * obx - rel1y * oby) / (obx * obx + oby * oby)
    dlx = -rel1x - s * obx
    dly = -rel1y - s * oby
    dist_sq_line = dlx * dlx + dly * dly

    if s < 0.0 and dist_sq1 <= radius_sq:
        # Collision with left vertex; ignore if non-convex.
        if c1 and dist_sq1 > 0.0:
            inv = 1.0 / math.sqrt(dist_sq1)
            return True, 0.0, 0.0, -rel1y * inv, rel1x * inv
        return False, 0.0, 0.0, 0.0, 0.0
    if s > 1.0 and dist_sq2 <= radius_sq:
        # Collision with right vertex; ignore if non-convex or if the next edge handles it.
        if c2 and rel2x * u2y - rel2y * u2x >= 0.0 and dist_sq2 > 0.0:
            inv = 1.0 / math.sqrt(dist_sq2)
            return True, 0.0, 0.0, -rel2y * inv, rel2x * inv
        return False, 0.0, 0.0, 0.0, 0.0
    if s >= 0.0 and s <= 1.0 and dist_sq_line <= radius_sq:
        # Collision with the edge itself.
        return True, 0.0, 0.0, -u1x, -u1y

    # No collision. Compute the legs; seen obliquely, both legs can come from one vertex.
    same = False  # both legs from one vertex (RVO2: obstacle1 == obstacle2)
    if s < 0.0 and dist_sq_line <= radius_sq:
        if not c1:
            return False, 0.0, 0.0, 0.0, 0.0  # left vertex defines the VO, non-convex: ignore
        same = True  # RVO2: obstacle2 = obstacle1
        p2x = p1x
        p2y = p1y
        u2x = u1x
        u2y = u1y
        c2 = c1
        leg1 = math.sqrt(dist_sq1 - radius_sq)
        llx = (rel1x * leg1 - rel1y * radius) / dist_sq1
        lly = (rel1x * radius + rel1y * leg1) / dist_sq1
        rlx = (rel1x * leg1 + rel1y * radius) / dist_sq1
        rly = (-rel1x * radius + rel1y * leg1) / dist_sq1
    elif s > 1.0 and dist_sq_line <= radius_sq:
        if not c2:
            return False, 0.0, 0.0, 0.0, 0.0  # right vertex defines the VO, non-convex: ignore
        same = True  # RVO2: obstacle1 = obstacle2, whose previous vertex is the old obstacle1
        upx = u1x
        upy = u1y
        p1x = p2x
        p1y = p2y
        u1x = u2x
        u1y = u2y
        c1 = c2
        leg2 = math.sqrt(dist_sq2 - radius_sq)
        llx = (rel2x * leg2 - rel2y * radius) / dist_sq2
        lly = (rel2x * radius + rel2y * leg2) / dist_sq2
        rlx = (rel2x * leg2 + rel2y * radius) / dist_sq2
        rly = (-rel2x * radius + rel2y * leg2) / dist_sq2
    else:
        if c1:
            leg1 = math.sqrt(dist_sq1 - radius_sq)
            llx = (rel1x * leg1 - rel1y * radius) / dist_sq1
            lly = (rel1x * radius + rel1y * leg1) / dist_sq1
        else:  # left vertex non-convex: the left leg extends the cut-off line
            llx = -u1x
            lly = -u1y
        if c2:
            leg2 = math.sqrt(dist_sq2 - radius_sq)
            rlx = (rel2x * leg2 + rel2y * radius) / dist_sq2
            rly = (-rel2x * radius + rel2y * leg2) / dist_sq2
        else:  # right vertex non-convex: the right leg extends the cut-off line
            rlx = u1x
            rly = u1y

    # Legs can never point into a neighbouring edge at a convex vertex: take that edge's
    # cut-off line instead. If the velocity projects on such a "foreign" leg, add nothing.
    left_foreign = False
    right_foreign = False
    if c1 and llx * (-upy) - lly * (-upx) >= 0.0:
        llx = -upx
        lly = -upy
        left_foreign = True
    if c2 and rlx * u2y - rly * u2x <= 0.0:
        rlx = u2x
        rly = u2y
        right_foreign = True

    # Cut-off centres.
    lcx = inv_tau * (p1x - pos_x)
    lcy = inv_tau * (p1y - pos_y)
    rcx = inv_tau * (p2x - pos_x)
    rcy = inv_tau * (p2y - pos_y)
    cvx = rcx - lcx
    cvy = rcy - lcy

    # Project the current velocity on the velocity obstacle.
    if same:
        t = 0.5
    else:
        t = ((vel_x - lcx) * cvx + (vel_y - lcy) * cvy) / (cvx * cvx + cvy * cvy)
    t_left = (vel_x - lcx) * llx + (vel_y - lcy) * lly
    t_right = (vel_x - rcx) * rlx + (vel_y - rcy) * rly

    if (t < 0.0 and t_left < 0.0) or (same and t_left < 0.0 and t_right < 0.0):
        # Project on the left cut-off circle.
        wx = vel_x - lcx
        wy = vel_y - lcy
        wl = math.sqrt(wx * wx + wy * wy)
        if wl == 0.0:
            return False, 0.0, 0.0, 0.0, 0.0
        ux = wx / wl
        uy = wy / wl
        return True, lcx + radius * inv_tau * ux, lcy + radius * inv_tau * uy, uy, -ux
    if t > 1.0 and t_right < 0.0:
        # Project on the right cut-off circle.
        wx = vel_x - rcx
        wy = vel_y - rcy
        wl = math.sqrt(wx * wx + wy * wy)
        if wl == 0.0:
            return False, 0.0, 0.0, 0.0, 0.0
        ux = wx / wl
        uy = wy / wl
        return True, rcx + radius * inv_tau * ux, rcy + radius * inv_tau * uy, uy, -ux

    # Project on the left leg, the right leg or the cut-off line, whichever is closest.
    inf = np.inf
    if t < 0.0 or t > 1.0 or same:
        dsq_cut = inf
    else:
        ex = vel_x - (lcx + t * cvx)
        ey = vel_y - (lcy + t * cvy)
        dsq_cut = ex * ex + ey * ey
    if t_left < 0.0:
        dsq_left = inf
    else:
        ex = vel_x - (lcx + t_left * llx)
        ey = vel_y - (lcy + t_left * lly)
        dsq_left = ex * ex + ey * ey
    if t_right < 0.0:
        dsq_right = inf
    else:
        ex = vel_x - (rcx + t_right * rlx)
        ey = vel_y - (rcy + t_right * rly)
        dsq_right = ex * ex + ey * ey

    if dsq_cut <= dsq_left and dsq_cut <= dsq_right:
        dx = -u1x
        dy = -u1y
        return True, lcx + radius * inv_tau * (-dy), lcy + radius * inv_tau * dx, dx, dy
    if dsq_left <= dsq_right:
        if left_foreign:
            return False, 0.0, 0.0, 0.0, 0.0
        return True, lcx + radius * inv_tau * (-lly), lcy + radius * inv_tau * llx, llx, lly
    if right_foreign:
        return False, 0.0, 0.0, 0.0, 0.0
    dx = -rlx
    dy = -rly
    return True, rcx + radius * inv_tau * (-dy), rcy + radius * inv_tau * dx, dx, dy


@njit(cache=True)
def disc_orca_line(
    rel_x,
    rel_y,
    rvel_x,
    rvel_y,
    own_vx,
    own_vy,
    combined_radius,
    inv_tau,
    inv_dt,
    share,
    contact_mode,
    tie_sign,
):
    """The ORCA line against a disc-shaped neighbour, as RVO2's agent lines.

    rel = other position - own position, rvel = own velocity - other velocity, own_v = own
    velocity (the line passes through ``own_v + share * u``). ``share`` is the part of the
    avoidance this agent takes (0.5 reciprocal, 1.0 for a static or standing neighbour). On
    overlap, ``contact_mode`` 0 uses the time step as horizon (RVO2 agents), 1 gives RVO2's
    obstacle-vertex contact line (no velocity deeper into the disc). ``tie_sign`` (+1 or -1,
    opposite for the two agents of a pair) breaks the tie of coincident centres.

    Returns (valid, point x, point y, direction x, direction y); scalars only, because numba
    calls that take arrays pay reference counting in this hot loop.
    """
    dist_sq = rel_x * rel_x + rel_y * rel_y
    combined_sq = combined_radius * combined_radius
    if dist_sq > combined_sq:
        # No collision. w: vector from the cut-off centre to the relative velocity.
        wx = rvel_x - inv_tau * rel_x
        wy = rvel_y - inv_tau * rel_y
        w_len_sq = wx * wx + wy * wy
        dot1 = wx * rel_x + wy * rel_y
        if dot1 < 0.0 and dot1 * dot1 > combined_sq * w_len_sq:
            # Project on the cut-off circle.
            w_len = math.sqrt(w_len_sq)
            ux = wx / w_len
            uy = wy / w_len
            dx = uy
            dy = -ux
            k = combined_radius * inv_tau - w_len
            u_x = k * ux
            u_y = k * uy
        else:
            # Project on the legs.
            leg = math.sqrt(dist_sq - combined_sq)
            if rel_x * wy - rel_y * wx > 0.0:  # left leg
                dx = (rel_x * leg - rel_y * combined_radius) / dist_sq
                dy = (rel_x * combined_radius + rel_y * leg) / dist_sq
            else:  # right leg
                dx = -(rel_x * leg + rel_y * combined_radius) / dist_sq
                dy = -(-rel_x * combined_radius + rel_y * leg) / dist_sq
            dot2 = rvel_x * dx + rvel_y * dy
            u_x = dot2 * dx - rvel_x
            u_y = dot2 * dy - rvel_y
    elif contact_mode == 1:
        # Static disc already touched: forbid velocities deeper into it (RVO2's vertex line).
        dist = math.sqrt(dist_sq)
        if dist == 0.0:
            return False, 0.0, 0.0, 0.0, 0.0
        return True, 0.0, 0.0, -rel_y / dist, rel_x / dist
    else:
        # Collision: project on the cut-off circle of the time step.
        wx = rvel_x - inv_dt * rel_x
        wy = rvel_y - inv_dt * rel_y
        w_len = math.sqrt(wx * wx + wy * wy)
        if w_len == 0.0:
            # rvel = rel / dt exactly: RVO2 divides by zero here. Push straight away from the
            # other (rel flips sign between the two agents; tie_sign when rel is zero too).
            dist = math.sqrt(dist_sq)
            if dist > 0.0:
                ux = -rel_x / dist
                uy = -rel_y / dist
            else:
                ux = tie_sign
                uy = 0.0
        else:
            ux = wx / w_len
            uy = wy / w_len
        dx = uy
        dy = -ux
        k = combined_radius * inv_dt - w_len
        u_x = k * ux
        u_y = k * uy
    return True, own_vx + share * u_x, own_vy + share * u_y, dx, dy


# --------------------------------------------------------------------------- neighbours


@njit(cache=True, inline="always")
def dist_sq_point_segment(ax, ay, bx, by, cx, cy):
    """RVO2 ``distSqPointLineSegment``: squared distance from c to segment a-b."""
    abx = bx - ax
    aby = by - ay
    r = ((cx - ax) * abx + (cy - ay) * aby) / (abx * abx + aby * aby)
    if r < 0.0:
        return (cx - ax) * (cx - ax) + (cy - ay) * (cy - ay)
    if r > 1.0:
        return (cx - bx) * (cx - bx) + (cy - by) * (cy - by)
    ex = cx - (ax + r * abx)
    ey = cy - (ay + r * aby)
    return ex * ex + ey * ey


@njit(cache=True)
def build_agent_tree(positions, agent_i, order, tree_i, tree_f, stack):
    """RVO2 ``KdTree::buildAgentTree`` over the visible agents; returns their count m.

    ``order`` is RVO2's persistent agent permutation (visible agents are moved to its front,
    keeping their order). Node k: ``tree_i[k]`` = begin, end, left, right into ``order``;
    ``tree_f[k]`` = min x, max x, min y, max y. ``stack`` (>= 3 * (2n + 1) ints) is scratch.
    """
    n = positions.shape[0]
    m = 0
    for k in range(n):
        if agent_i[k, STATUS] != INACTIVE:
            m += 1
    if m < n:  # stable partition: visible first (stack as temporary)
        m = 0
        for k in range(n):
            if agent_i[order[k], STATUS] != INACTIVE:
                stack[m] = order[k]
                m += 1
        h = m
        for k in range(n):
            if agent_i[order[k], STATUS] == INACTIVE:
                stack[h] = order[k]
                h += 1
        for k in range(n):
            order[k] = stack[k]
    if m == 0:
        return 0
    if m <= MAX_LEAF_SIZE:  # a single leaf: its box is never looked at
        tree_i[0, 0] = 0
        tree_i[0, 1] = m
        return m
    stack[0] = 0
    stack[1] = m
    stack[2] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        begin = stack[3 * sp]
        end = stack[3 * sp + 1]
        node = stack[3 * sp + 2]
        tree_i[node, 0] = begin
        tree_i[node, 1] = end
        a = order[begin]
        min_x = max_x = positions[a, 0]
        min_y = max_y = positions[a, 1]
        for k in range(begin + 1, end):
            a = order[k]
            max_x = max(max_x, positions[a, 0])
            min_x = min(min_x, positions[a, 0])
            max_y = max(max_y, positions[a, 1])
            min_y = min(min_y, positions[a, 1])
        tree_f[node, 0] = min_x
        tree_f[node, 1] = max_x
        tree_f[node, 2] = min_y
        tree_f[node, 3] = max_y
        if end - begin > MAX_LEAF_SIZE:
            axis = 0 if max_x - min_x > max_y - min_y else 1
            split = 0.5 * (max_x + min_x) if axis == 0 else 0.5 * (max_y + min_y)
            left = begin
            right = end
            while left < right:
                while left < right and positions[order[left], axis] < split:
                    left += 1
                while right > left and positions[order[right - 1], axis] >= split:
                    right -= 1
                if left < right:
                    tmp = order[left]
                    order[left] = order[right - 1]
                    order[right - 1] = tmp
                    left += 1
                    right -= 1
            if left == begin:
                left += 1
            tree_i[node, 2] = node + 1
            tree_i[node, 3] = node + 2 * (left - begin)
            stack[3 * sp] = left  # right child, built after the left one
            stack[3 * sp + 1] = end
            stack[3 * sp + 2] = tree_i[node, 3]
            sp += 1
            stack[3 * sp] = begin
            stack[3 * sp + 1] = left
            stack[3 * sp + 2] = node + 1
            sp += 1
    return m


@njit(cache=True, inline="always")
def _box_dist_sq(min_x, max_x, min_y, max_y, px, py):
    """Squared distance from (px, py) to a kd-tree node's box (0 inside)."""
    dx = max(0.0, min_x - px) + max(0.0, px - max_x)
    dy = max(0.0, min_y - py) + max(0.0, py - max_y)
    return dx * dx + dy * dy


# --------------------------------------------------------------------------- behaviour


@njit(cache=True, inline="always")
def _is_paused(t, route, first, count):
    for k in range(first, first + count):
        if route[k, 0] - TIME_EPS <= t < route[k, 1] - TIME_EPS:
            return True
    return False


@njit(cache=True)
def update_behaviour(t, positions, agent_f, agent_i, route, arrival):
    """Status at time t, waypoint switching on arrival, preferred velocities into agent_f."""
    n = positions.shape[0]
    for i in range(n):
        agent_f[i, PREF_VX] = 0.0
        agent_f[i, PREF_VY] = 0.0
        if t < agent_f[i, ENTER_TIME] - TIME_EPS:
            agent_i[i, STATUS] = INACTIVE
            continue
        if (
            agent_i[i, FINISHED] != 0
            or agent_f[i, MAX_SPEED] <= 0.0
            or _is_paused(t, route, agent_i[i, PAUSE_START], agent_i[i, PAUSE_COUNT])
        ):
            agent_i[i, STATUS] = STANDING
            continue
        row = agent_i[i, WP_START] + agent_i[i, WP_INDEX]
        gx = route[row, 0] - positions[i, 0]
        gy = route[row, 1] - positions[i, 1]
        dist = math.sqrt(gx * gx + gy * gy)
        if dist < arrival:
            if agent_i[i, WP_INDEX] < agent_i[i, WP_COUNT] - 1:
                agent_i[i, WP_INDEX] += 1
            elif agent_i[i, LOOP] != 0:
                agent_i[i, WP_INDEX] = 0
            else:
                agent_i[i, FINISHED] = 1  # stands at its last waypoint from now on
                agent_i[i, STATUS] = STANDING
                continue
            row = agent_i[i, WP_START] + agent_i[i, WP_INDEX]
            gx = route[row, 0] - positions[i, 0]
            gy = route[row, 1] - positions[i, 1]
            dist = math.sqrt(gx * gx + gy * gy)
        agent_i[i, STATUS] = MOVING
        if dist > 0.0:
            # RVO2 examples: toward the goal at min(preferred speed, distance to goal).
            speed = min(agent_f[i, PREF_SPEED], dist)
            agent_f[i, PREF_VX] = gx / dist * speed
            agent_f[i, PREF_VY] = gy / dist * speed


# --------------------------------------------------------------------------- the whole step


@njit(cache=True)
def crowd_step(
    dt,
    positions,
    velocities,
    radii,
    active,
    agent_f,
    agent_i,
    route,
    obst_f,
    obst_i,
    discs,
    sim,
    work,
    iwork,
    tree_i,
    tree_f,
    lines,
):
    """One RVO2 ``doStep`` for the whole crowd, behaviour included; advances ``sim[SIM_T]``.

    Per moving agent: RVO2 ``Agent::computeNeighbors`` + ``computeNewVelocity``. That body is
    written out here rather than in helpers taking arrays: numba reference-counts every array
    passed to a function, which cost more than the ORCA maths itself. Sizes of the scratch
    arrays: ``scratch_sizes``.
    """
    n = positions.shape[0]
    t = sim[SIM_T]
    max_neighbors = int(sim[SIM_MAX_NEIGHBORS])
    n_vert = obst_f.shape[0]
    n_disc = discs.shape[0]
    n_sort = max(n_vert, n_disc, 1)
    nb_key = work[:max_neighbors]
    ob_key = work[max_neighbors : max_neighbors + n_sort]
    stack_d = work[max_neighbors + n_sort :]
    nb_idx = iwork[:max_neighbors]
    ob_idx = iwork[max_neighbors : max_neighbors + n_sort]
    order = iwork[max_neighbors + n_sort : max_neighbors + n_sort + n]
    stack_i = iwork[max_neighbors + n_sort + n :]
    line_buf = lines[0]
    proj = lines[1]
    tau_obst = sim[SIM_TAU_OBST]
    inv_tau_obst = 1.0 / tau_obst
    inv_tau = 1.0 / sim[SIM_TAU]
    inv_dt = 1.0 / dt
    nd = sim[SIM_NEIGHBOR_DIST]

    update_behaviour(t, positions, agent_f, agent_i, route, sim[SIM_ARRIVAL])
    n_visible = build_agent_tree(positions, agent_i, order, tree_i, tree_f, stack_i)

    for i in range(n):
        if agent_i[i, STATUS] != MOVING:
            continue
        px = positions[i, 0]
        py = positions[i, 1]
        vx = velocities[i, 0]
        vy = velocities[i, 1]
        r = radii[i]
        max_speed = agent_f[i, MAX_SPEED]

        # Obstacle edges within range whose outer side the agent is on, nearest first
        # (RVO2 insertObstacleNeighbor: insertion sort by squared distance).
        obst_range = tau_obst * max_speed + r
        range_sq = obst_range * obst_range
        n_ob = 0
        for k in range(n_vert):
            k2 = obst_i[k, 0]
            ax = obst_f[k, 0]
            ay = obst_f[k, 1]
            bx = obst_f[k2, 0]
            by = obst_f[k2, 1]
            if (ax - px) * (by - ay) - (ay - py) * (bx - ax) < 0.0:
                d_sq = dist_sq_point_segment(ax, ay, bx, by, px, py)
                if d_sq < range_sq:
                    n_ob += 1
                    q = n_ob - 1
                    while q != 0 and d_sq < ob_key[q - 1]:
                        ob_key[q] = ob_key[q - 1]
                        ob_idx[q] = ob_idx[q - 1]
                        q -= 1
                    ob_key[q] = d_sq
                    ob_idx[q] = k
        n_lines = 0
        for q in range(n_ob):
            o1 = ob_idx[q]
            o2 = obst_i[o1, 0]
            op = obst_i[o1, 1]
            # Already covered by a previous obstacle line? (both cut-off discs behind it)
            c1x = inv_tau_obst * (obst_f[o1, 0] - px)
            c1y = inv_tau_obst * (obst_f[o1, 1] - py)
            c2x = inv_tau_obst * (obst_f[o2, 0] - px)
            c2y = inv_tau_obst * (obst_f[o2, 1] - py)
            covered = False
            for jl in range(n_lines):
                lpx = line_buf[jl, 0]
                lpy = line_buf[jl, 1]
                ldx = line_buf[jl, 2]
                ldy = line_buf[jl, 3]
                if (c1x - lpx) * ldy - (c1y - lpy) * ldx - inv_tau_obst * r >= -RVO_EPSILON and (
                    c2x - lpx
                ) * ldy - (c2y - lpy) * ldx - inv_tau_obst * r >= -RVO_EPSILON:
                    covered = True
                    break
            if covered:
                continue
            ok, lpx, lpy, ldx, ldy = edge_orca_line(
                obst_f[o1, 0], obst_f[o1, 1], obst_f[o1, 2], obst_f[o1, 3], obst_i[o1, 2] != 0,
                obst_f[o2, 0], obst_f[o2, 1], obst_f[o2, 2], obst_f[o2, 3], obst_i[o2, 2] != 0,
                obst_f[op, 2], obst_f[op, 3], px, py, vx, vy, r, inv_tau_obst,
            )  # fmt: skip
            if ok:
                line_buf[n_lines, 0] = lpx
                line_buf[n_lines, 1] = lpy
                line_buf[n_lines, 2] = ldx
                line_buf[n_lines, 3] = ldy
                n_lines += 1

        # Static discs within range of their surface, nearest first; hard lines like the edges.
        m = 0
        for k in range(n_disc):
            ddx = discs[k, 0] - px
            ddy = discs[k, 1] - py
            gap = math.sqrt(ddx * ddx + ddy * ddy) - discs[k, 2]
            if gap < obst_range:
                m += 1
                q = m - 1
                while q != 0 and gap < ob_key[q - 1]:
                    ob_key[q] = ob_key[q - 1]
                    ob_idx[q] = ob_idx[q - 1]
                    q -= 1
                ob_key[q] = gap
                ob_idx[q] = k
        for q in range(m):
            k = ob_idx[q]
            # A static obstacle takes no share of the avoidance: share 1.0.
            ok, lpx, lpy, ldx, ldy = disc_orca_line(
                discs[k, 0] - px, discs[k, 1] - py, vx, vy, vx, vy, r + discs[k, 2],
                inv_tau_obst, inv_dt, 1.0, 1, 1.0,
            )  # fmt: skip
            if ok:
                line_buf[n_lines, 0] = lpx
                line_buf[n_lines, 1] = lpy
                line_buf[n_lines, 2] = ldx
                line_buf[n_lines, 3] = ldy
                n_lines += 1
        n_obst_lines = n_lines

        # Agent neighbours: RVO2 computeAgentNeighbors over the kd-tree, i.e. the nearest
        # max_neighbors visible agents within neighbor_dist, nearest first.
        n_nb = 0
        if max_neighbors > 0 and n_visible > 0:
            range_sq = nd * nd
            sp = 1
            stack_i[0] = 0
            stack_d[0] = 0.0
            while sp > 0:
                sp -= 1
                node = stack_i[sp]
                if stack_d[sp] >= range_sq:
                    continue  # the range shrank since this node was queued
                begin = tree_i[node, 0]
                end = tree_i[node, 1]
                if end - begin <= MAX_LEAF_SIZE:
                    for kk in range(begin, end):
                        j = order[kk]
                        if j == i:
                            continue
                        ddx = px - positions[j, 0]
                        ddy = py - positions[j, 1]
                        d_sq = ddx * ddx + ddy * ddy
                        if d_sq < range_sq:  # RVO2 insertAgentNeighbor
                            if n_nb < max_neighbors:
                                n_nb += 1
                            q = n_nb - 1
                            while q != 0 and d_sq < nb_key[q - 1]:
                                nb_key[q] = nb_key[q - 1]
                                nb_idx[q] = nb_idx[q - 1]
                                q -= 1
                            nb_key[q] = d_sq
                            nb_idx[q] = j
                            if n_nb == max_neighbors:
                                range_sq = nb_key[n_nb - 1]
                else:
                    left = tree_i[node, 2]
                    right = tree_i[node, 3]
                    d_left = _box_dist_sq(
                        tree_f[left, 0], tree_f[left, 1], tree_f[left, 2], tree_f[left, 3], px, py
                    )
                    d_right = _box_dist_sq(
                        tree_f[right, 0], tree_f[right, 1], tree_f[right, 2], tree_f[right, 3],
                        px, py,
                    )  # fmt: skip
                    if d_left < d_right:  # visit the nearer child first (pushed last)
                        if d_left < range_sq:
                            stack_i[sp] = right
                            stack_d[sp] = d_right
                            stack_i[sp + 1] = left
                            stack_d[sp + 1] = d_left
                            sp += 2
                    elif d_right < range_sq:
                        stack_i[sp] = left
                        stack_d[sp] = d_left
                        stack_i[sp + 1] = right
                        stack_d[sp + 1] = d_right
                        sp += 2
        for q in range(n_nb):
            j = nb_idx[q]
            ok, lpx, lpy, ldx, ldy = disc_orca_line(
                positions[j, 0] - px, positions[j, 1] - py, vx - velocities[j, 0],
                vy - velocities[j, 1], vx, vy, r + radii[j], inv_tau, inv_dt,
                0.5 if agent_i[j, STATUS] == MOVING else 1.0, 0, 1.0 if i < j else -1.0,
            )  # fmt: skip
            line_buf[n_lines, 0] = lpx
            line_buf[n_lines, 1] = lpy
            line_buf[n_lines, 2] = ldx
            line_buf[n_lines, 3] = ldy
            n_lines += 1

        fail, rx, ry = linear_program2(
            line_buf, n_lines, max_speed, agent_f[i, PREF_VX], agent_f[i, PREF_VY], False
        )
        if fail < n_lines:
            rx, ry = linear_program3(line_buf, n_lines, n_obst_lines, fail, max_speed, rx, ry, proj)
        agent_f[i, NEW_VX] = rx
        agent_f[i, NEW_VY] = ry

    for i in range(n):
        if agent_i[i, STATUS] == MOVING:
            velocities[i, 0] = agent_f[i, NEW_VX]
            velocities[i, 1] = agent_f[i, NEW_VY]
            positions[i, 0] += agent_f[i, NEW_VX] * dt
            positions[i, 1] += agent_f[i, NEW_VY] * dt
        else:
            velocities[i, 0] = 0.0
            velocities[i, 1] = 0.0
    t_new = t + dt
    sim[SIM_T] = t_new
    for i in range(n):
        if active[i] or t_new < agent_f[i, ENTER_TIME] - TIME_EPS:
            continue
        # A walk-in enters only onto a free start: while an active pedestrian overlaps its
        # disc there (one that detoured over it), it waits a step (its enter time moves on).
        blocked = False
        for j in range(n):
            if j != i and active[j]:
                dx = positions[j, 0] - positions[i, 0]
                dy = positions[j, 1] - positions[i, 1]
                rr = radii[i] + radii[j]
                if dx * dx + dy * dy < rr * rr:
                    blocked = True
                    break
        if blocked:
            agent_f[i, ENTER_TIME] = t_new + dt
        else:
            active[i] = True


def order_offset(max_neighbors: int, n_vertices: int, n_discs: int) -> int:
    """Where RVO2's persistent agent order starts in ``iwork`` (after the sort indices)."""
    return max_neighbors + max(n_vertices, n_discs, 1)


def scratch_sizes(
    n_agents: int, max_neighbors: int, n_vertices: int, n_discs: int
) -> tuple[int, int, int, int]:
    """Lengths of (work floats, iwork ints, kd-tree nodes, line rows) for ``crowd_step``."""
    n_sort = max(n_vertices, n_discs, 1)
    n_nodes = max(2 * n_agents, 1)
    n_stack = 3 * (2 * n_agents + 2)
    n_lines = max(n_vertices + n_discs + max_neighbors, 1)
    return (
        max_neighbors + n_sort + n_stack,
        max_neighbors + n_sort + n_agents + n_stack,
        n_nodes,
        n_lines,
    )
