"""Compiled per-step kernels of the task layer (numba, ``cache=True``, no fastmath).

Each kernel is the loop form of a numpy reference in ``ssw.task`` and is tested against it:

- ``pool_into``: ``pool_scan`` + clipping, written into the history ring buffer;
- ``gather_calibrated``: ``calibrate_history`` on the ring buffer, oldest frame first;
- ``count_social_violations``: the social-zone test of ``ssw.task.reward`` (separating axes
  in centre / half-extent form; touching counts as intersecting, as in
  ``rectangles_intersect``).

They exist because the numpy versions cost ~100 us per env step in small-array overhead, which
is most of the 500 us budget of 2,000 env steps/s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def pool_into(frames, n_out, lo, hi, buf, rows, col0):
    """Min-pool frames (k, n_in) to n_out beams, clip to [lo, hi], write buf[rows[i], col0:].

    Windows of n_in // n_out beams, the left-over ones join the last window; NaN propagates
    (as in np.min and np.clip).
    """
    n_in = frames.shape[1]
    w = n_in // n_out
    for i in range(frames.shape[0]):
        row = rows[i]
        for j in range(n_out):
            start = j * w
            end = start + w if j < n_out - 1 else n_in
            m = frames[i, start]
            for q in range(start + 1, end):
                v = frames[i, q]
                if v < m or v != v:
                    m = v
            if m < lo:
                m = lo
            elif m > hi:
                m = hi
            buf[row, col0 + j] = m


@njit(cache=True)
def gather_calibrated(buf, head, nxt, beam_step, nb, out):
    """Calibrated history (F, nb) from the ring ``buf`` (F, 3 nb) padded with max range.

    Slot ``nxt`` holds the oldest frame, slot ``nxt - 1`` the newest. Frame i is shifted by
    s_i = rint(wrap(h_i - h_now) / beam_step) beams toward higher index, |s_i| <= nb.
    """
    nf = buf.shape[0]
    h_now = head[(nxt - 1) % nf]
    for i in range(nf):
        slot = (nxt + i) % nf
        d = (head[slot] - h_now + math.pi) % TWO_PI - math.pi
        s = int(np.rint(d / beam_step))
        if s > nb:
            s = nb
        elif s < -nb:
            s = -nb
        base = nb - s
        for j in range(nb):
            out[i, j] = buf[slot, base + j]


@njit(cache=True)
def _axis_radius(hl, hw, ux, uy, ax, ay):
    """Half-width of a rectangle (half extents hl along u, hw across) projected on axis a."""
    return hl * abs(ux * ax + uy * ay) + hw * abs(-uy * ax + ux * ay)


@njit(cache=True)
def count_social_violations(
    x,
    y,
    heading,
    speed,
    r_robot,
    ped_pos,
    ped_vel,
    ped_radius,
    ped_active,
    d_min,
    horizon,
    radius_sq,
    min_speed,
    mask,
):
    """(violations, considered); ``mask`` (N,) bool is set for violating pedestrians.

    Robot zone: from (x, y) along ``heading``, length r/2 + d_min + horizon * speed, half
    width r. Considered: active pedestrians with centre distance^2 <= radius_sq. Violation:
    a considered pedestrian faster than ``min_speed`` whose zone intersects the robot's.
    """
    ua_x = math.cos(heading)
    ua_y = math.sin(heading)
    la = 0.5 * r_robot + d_min + horizon * speed
    hla = 0.5 * la
    hwa = r_robot
    ca_x = x + hla * ua_x
    ca_y = y + hla * ua_y
    k = 0
    n = 0
    for j in range(ped_pos.shape[0]):
        mask[j] = False
        if not ped_active[j]:
            continue
        px = ped_pos[j, 0]
        py = ped_pos[j, 1]
        if (px - x) * (px - x) + (py - y) * (py - y) > radius_sq:
            continue
        n += 1
        vx = ped_vel[j, 0]
        vy = ped_vel[j, 1]
        sp = math.hypot(vx, vy)
        if not sp > min_speed:
            continue
        ub_x = vx / sp
        ub_y = vy / sp
        hlb = 0.5 * (0.5 * ped_radius[j] + d_min + horizon * sp)
        hwb = ped_radius[j]
        dx = px + hlb * ub_x - ca_x
        dy = py + hlb * ub_y - ca_y
        separated = False
        # Candidate axes: the robot zone's along / across, then the pedestrian zone's.
        for q in range(4):
            if q == 0:
                ax, ay = ua_x, ua_y
            elif q == 1:
                ax, ay = -ua_y, ua_x
            elif q == 2:
                ax, ay = ub_x, ub_y
            else:
                ax, ay = -ub_y, ub_x
            ra = _axis_radius(hla, hwa, ua_x, ua_y, ax, ay)
            rb = _axis_radius(hlb, hwb, ub_x, ub_y, ax, ay)
            if abs(dx * ax + dy * ay) > ra + rb:
                separated = True
                break
        if not separated:
            mask[j] = True
            k += 1
    return k, n
