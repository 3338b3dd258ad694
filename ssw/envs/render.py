"""Top-down RGB frames of a scene and a WorldState (numpy + PIL only; no matplotlib here).

Drawn, back to front: the scene bounds, static obstacles (grey), the social zones of moving
pedestrians (outlined; red when the robot's zone intersects them), pedestrians (blue discs),
the laser returns (orange dots), the goal (red cross in its tolerance circle), the robot's
ego zone (circle) and social zone (rectangle), and the robot (green disc with a heading line).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from ssw.geometry.shapes import obstacle_outline
from ssw.scene import Circle, Scene
from ssw.task.reward import RewardConfig, robot_zone, social_violations, social_zone
from ssw.types import WorldState

BACKGROUND = (255, 255, 255)
BOUNDS = (170, 170, 170)
OBSTACLE = (90, 90, 90)
PEDESTRIAN = (40, 90, 220)
ZONE = (120, 160, 235)
ZONE_HIT = (225, 40, 40)
LASER = (255, 140, 0)
GOAL = (200, 0, 0)
ROBOT = (30, 160, 60)
EGO_ZONE = (110, 200, 120)
ROBOT_ZONE = (20, 110, 40)
HEADING = (0, 0, 0)


class _View:
    """World [m] -> pixel mapping that fits the scene bounds into (width, height)."""

    def __init__(self, bounds: tuple[float, float, float, float], width: int, height: int):
        x0, y0, x1, y1 = bounds
        margin = 10
        self.scale = min((width - 2 * margin) / (x1 - x0), (height - 2 * margin) / (y1 - y0))
        self.ox = 0.5 * (width - self.scale * (x1 - x0)) - self.scale * x0
        self.oy = 0.5 * (height + self.scale * (y1 - y0)) + self.scale * y0
        self.height = height

    def px(self, x: float, y: float) -> tuple[float, float]:
        return (self.ox + self.scale * x, self.oy - self.scale * y)  # y up in the world

    def pts(self, xy: np.ndarray) -> list[tuple[float, float]]:
        return [self.px(float(p[0]), float(p[1])) for p in xy]

    def disc(self, x: float, y: float, r: float) -> list[float]:
        cx, cy = self.px(x, y)
        rp = r * self.scale
        return [cx - rp, cy - rp, cx + rp, cy + rp]


def render_frame(
    scene: Scene,
    state: WorldState,
    raw_scan: np.ndarray | None = None,
    scan_pose: np.ndarray | None = None,
    laser: Any = None,
    laser_mount: tuple[float, float, float] = (0.0, 0.0, 0.0),
    reward_cfg: RewardConfig | None = None,
    size: tuple[int, int] = (480, 480),
) -> np.ndarray:
    """An (height, width, 3) uint8 top-down frame.

    ``raw_scan`` (n_beams,) [m] taken at ``scan_pose`` (x, y, theta) is drawn as dots where it
    returns (below ``laser.range_max``); ``laser`` is a LaserConfig-like object with
    ``fov_rad``, ``n_beams`` and ``range_max``; ``laser_mount`` = (x, y, yaw) in the robot frame.
    """
    reward_cfg = reward_cfg if reward_cfg is not None else RewardConfig()
    width, height = size
    view = _View(scene.bounds, width, height)
    img = Image.new("RGB", (width, height), BACKGROUND)
    draw = ImageDraw.Draw(img)
    b = scene.bounds
    draw.rectangle([*view.px(b[0], b[3]), *view.px(b[2], b[1])], outline=BOUNDS, width=1)

    for ob in scene.obstacles:
        if isinstance(ob, Circle):
            draw.ellipse(view.disc(ob.center[0], ob.center[1], ob.radius), fill=OBSTACLE)
            continue
        verts = obstacle_outline(ob)
        if len(verts) == 2:
            draw.line(view.pts(verts), fill=OBSTACLE, width=2)
        else:
            draw.polygon(view.pts(verts), fill=OBSTACLE)

    # Pedestrians and their social zones.
    _, _, hit = social_violations(state, reward_cfg)
    speed = np.hypot(state.ped_vel[:, 0], state.ped_vel[:, 1])
    for i in np.flatnonzero(state.ped_active):
        if speed[i] > reward_cfg.moving_speed_mps:
            heading = math.atan2(state.ped_vel[i, 1], state.ped_vel[i, 0])
            zone = social_zone(state.ped_pos[i], heading, speed[i], state.ped_radius[i], reward_cfg)
            draw.polygon(view.pts(zone), outline=ZONE_HIT if hit[i] else ZONE)
    for i in np.flatnonzero(state.ped_active):
        x, y = state.ped_pos[i]
        draw.ellipse(view.disc(float(x), float(y), float(state.ped_radius[i])), fill=PEDESTRIAN)

    # Laser returns.
    if raw_scan is not None and laser is not None:
        pose = state.pose if scan_pose is None else scan_pose
        x, y, th = (float(v) for v in pose)
        mx, my, myaw = laser_mount
        lx = x + math.cos(th) * mx - math.sin(th) * my
        ly = y + math.sin(th) * mx + math.cos(th) * my
        r = np.asarray(raw_scan, dtype=np.float64)
        ang = th + myaw + np.linspace(-laser.fov_rad / 2, laser.fov_rad / 2, len(r))
        ret = r < laser.range_max - 1e-6
        px = view.ox + view.scale * (lx + r[ret] * np.cos(ang[ret]))
        py = view.oy - view.scale * (ly + r[ret] * np.sin(ang[ret]))
        for u, v in zip(px.tolist(), py.tolist(), strict=True):
            draw.point((u, v), fill=LASER)

    # Goal.
    gx, gy = scene.robot.goal
    draw.ellipse(view.disc(gx, gy, scene.goal_tolerance_m), outline=GOAL)
    cx, cy = view.px(gx, gy)
    k = max(3.0, 0.5 * scene.goal_tolerance_m * view.scale)
    draw.line([cx - k, cy - k, cx + k, cy + k], fill=GOAL, width=2)
    draw.line([cx - k, cy + k, cx + k, cy - k], fill=GOAL, width=2)

    # Robot: ego zone, social zone, body, heading.
    x, y, th = (float(v) for v in state.pose)
    r_i = float(state.robot_radius)
    draw.ellipse(view.disc(x, y, r_i + reward_cfg.ego_margin_m), outline=EGO_ZONE)
    draw.polygon(view.pts(robot_zone(state, reward_cfg)), outline=ROBOT_ZONE)
    draw.ellipse(view.disc(x, y, r_i), fill=ROBOT)
    draw.line(
        [*view.px(x, y), *view.px(x + r_i * math.cos(th), y + r_i * math.sin(th))],
        fill=HEADING,
        width=2,
    )
    return np.asarray(img, dtype=np.uint8)
