"""Plots and videos of evaluation results (matplotlib, Agg canvas: no display, no pyplot state).

- :func:`grouped_bar_figure`: grouped bars per scenario / crowd size with 95 % error bars, one
  panel per metric, like the paper's Figs. 6-8;
- :func:`trajectory_figure`: one panel per episode, pedestrians blue, robot orange, like Fig. 10;
- :func:`episode_video`: an episode as a GIF (Pillow) or MP4 (needs ffmpeg on PATH).

Every file is written atomically (temp file in the same folder, then rename).
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import Polygon as PolygonPatch

from ssw.eval.records import Trajectory
from ssw.geometry.shapes import obstacle_outline
from ssw.metrics import Estimate
from ssw.scene import Circle, Scene

#: The paper's colours (Fig. 10): pedestrians blue, robot orange.
PED_COLOR = "tab:blue"
ROBOT_COLOR = "tab:orange"
OBSTACLE_COLOR = "0.55"
GOAL_COLOR = "tab:red"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic(path: str | os.PathLike[str], write: Callable[[str], None]) -> Path:
    """Call ``write(tmp_path)`` then rename onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual file mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 110) -> Path:
    """Save ``fig`` (format from the suffix) atomically."""
    FigureCanvasAgg(fig)
    fmt = Path(path).suffix.lstrip(".") or "png"
    # Fixed metadata keeps PNG bytes reproducible (no software/creation-time stamps).
    meta = {"Software": None} if fmt == "png" else None
    return _atomic(
        path,
        lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight", metadata=meta),
    )


# --------------------------------------------------------------------------- bars


def grouped_bars(
    ax: Any,
    groups: Sequence[str],
    methods: Sequence[str],
    values: Mapping[tuple[str, str], Estimate],
    ylabel: str,
    scale: float = 1.0,
    ylim: tuple[float, float] | None = None,
) -> None:
    """Bars for every (group, method) in ``values`` with asymmetric 95 % CI error bars.

    Missing or NaN cells are left empty. ``scale`` multiplies values (e.g. 100 for %).
    """
    n_m = max(1, len(methods))
    width = 0.8 / n_m
    x = np.arange(len(groups), dtype=float)
    for j, m in enumerate(methods):
        ests = [values.get((g, m)) for g in groups]
        v = np.array([np.nan if e is None else e.value * scale for e in ests])
        lo = np.array([np.nan if e is None else e.lo * scale for e in ests])
        hi = np.array([np.nan if e is None else e.hi * scale for e in ests])
        err = np.vstack([np.nan_to_num(v - lo), np.nan_to_num(hi - v)])
        err = np.clip(err, 0.0, None)
        ax.bar(x - 0.4 + width * (j + 0.5), v, width, yerr=err, capsize=2, label=m, ecolor="0.2")
    ax.set_xticks(x)
    ax.set_xticklabels(
        groups, rotation=45 if len(groups) > 4 else 0, ha="right" if len(groups) > 4 else "center"
    )
    ax.set_ylabel(ylabel)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.grid(axis="y", alpha=0.3)


def grouped_bar_figure(
    groups: Sequence[str],
    methods: Sequence[str],
    panels: Sequence[
        tuple[str, Mapping[tuple[str, str], Estimate], float, tuple[float, float] | None]
    ],
    title: str = "",
) -> Figure:
    """One panel per metric: (ylabel, {(group, method): Estimate}, scale, ylim)."""
    n = len(panels)
    ncols = 2 if n > 1 else 1
    nrows = math.ceil(n / ncols)
    width = max(6.0, 0.35 * len(groups) * max(1, len(methods)) / 2 + 2)
    fig = Figure(figsize=(width * ncols / 1.4, 3.2 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, (ylabel, vals, scale, ylim) in zip(axes, panels, strict=False):
        grouped_bars(ax, groups, methods, vals, ylabel, scale, ylim)
    for ax in axes[n:]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="upper center", ncol=len(labels), bbox_to_anchor=(0.5, 1.0))
    if title:
        fig.suptitle(title, y=1.04)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


# --------------------------------------------------------------------------- trajectories


def _as_scene(scene: Scene | Mapping[str, Any] | None) -> Scene | None:
    if scene is None or isinstance(scene, Scene):
        return scene
    return Scene.from_dict(dict(scene), "<record scene>")


def draw_obstacles(ax: Any, scene: Scene) -> None:
    for ob in scene.obstacles:
        if isinstance(ob, Circle):
            ax.add_patch(CirclePatch(ob.center, ob.radius, color=OBSTACLE_COLOR, lw=0))
            continue
        verts = obstacle_outline(ob)
        if verts is None:
            continue
        if len(verts) == 2:  # an ideal wall segment
            ax.plot(verts[:, 0], verts[:, 1], color=OBSTACLE_COLOR, lw=2)
        else:
            ax.add_patch(PolygonPatch(verts, closed=True, color=OBSTACLE_COLOR, lw=0))


def _extent(traj: Trajectory, scene: Scene | None, margin: float = 1.5) -> tuple[float, ...]:
    """A square view around the robot, the goal and the pedestrians, ``margin`` beyond them,
    within the scene bounds (so nearby obstacles show, but never the whole 20 m floor)."""
    pts = [traj.robot[:, :2], traj.goal[None]]
    act = traj.peds[traj.ped_active] if traj.peds.size else np.zeros((0, 2))
    pts.append(act.reshape(-1, 2))
    xy = np.concatenate(pts)
    lo, hi = xy.min(0), xy.max(0)
    c = 0.5 * (lo + hi)
    half = 0.5 * float((hi - lo).max()) + margin
    x0, y0 = c - half
    x1, y1 = c + half
    if scene is not None:
        b = scene.bounds
        x0, y0, x1, y1 = max(x0, b[0]), max(y0, b[1]), min(x1, b[2]), min(y1, b[3])
    return x0, x1, y0, y1


def draw_trajectory(
    ax: Any, traj: Trajectory, scene: Scene | Mapping[str, Any] | None = None
) -> None:
    """Pedestrian paths (blue, dot at the start, circle at the end), the robot's path (orange), start, goal, obstacles."""
    scene = _as_scene(scene)
    if scene is not None:
        draw_obstacles(ax, scene)
    for j in range(traj.peds.shape[1] if traj.peds.ndim == 3 else 0):
        act = traj.ped_active[:, j]
        if not act.any():
            continue
        p = traj.peds[act, j]
        ax.plot(p[:, 0], p[:, 1], color=PED_COLOR, lw=1.2, alpha=0.75)
        ax.add_patch(CirclePatch(p[-1], traj.ped_radius[j], fill=False, ec=PED_COLOR, lw=1))
        ax.plot(*p[0], "o", color=PED_COLOR, ms=3)
    r = traj.robot
    ax.plot(r[:, 0], r[:, 1], color=ROBOT_COLOR, lw=2.2)
    ax.add_patch(CirclePatch(r[-1, :2], traj.robot_radius, fill=False, ec=ROBOT_COLOR, lw=1.5))
    ax.plot(*r[0, :2], "s", color=ROBOT_COLOR, ms=6)
    ax.plot(*traj.goal, "*", color=GOAL_COLOR, ms=12)
    x0, x1, y0, y1 = _extent(traj, scene)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def trajectory_figure(
    panels: Sequence[tuple[Trajectory, Scene | Mapping[str, Any] | None, str]],
    ncols: int = 4,
    title: str = "",
) -> Figure:
    """One panel per (trajectory, scene, title)."""
    n = max(1, len(panels))
    ncols = min(ncols, n)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(3.4 * ncols, 3.4 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, (traj, scene, name) in zip(axes, panels, strict=False):
        draw_trajectory(ax, traj, scene)
        ax.set_title(name, fontsize=9)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------- video


def video_formats() -> list[str]:
    """Video suffixes this machine can write: gif always (Pillow), mp4 when ffmpeg is found."""
    from matplotlib import animation

    out = ["gif"]
    if animation.writers.is_available("ffmpeg"):
        out.append("mp4")
    return out


def episode_video(
    traj: Trajectory,
    scene: Scene | Mapping[str, Any] | None,
    path: str | os.PathLike[str],
    fps: float = 10.0,
    title: str = "",
) -> Path:
    """Animate an episode at the pedestrian sampling rate; GIF or MP4 by ``path``'s suffix."""
    from matplotlib import animation

    fmt = Path(path).suffix.lstrip(".").lower()
    if fmt not in ("gif", "mp4"):
        raise ValueError(f"video format must be .gif or .mp4, got {Path(path).name!r}")
    if fmt == "mp4" and "mp4" not in video_formats():
        raise RuntimeError("mp4 needs ffmpeg on PATH (not found); write a .gif instead")
    scene = _as_scene(scene)
    fig = Figure(figsize=(5, 5))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    if scene is not None:
        draw_obstacles(ax, scene)
    x0, x1, y0, y1 = _extent(traj, scene)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.plot(*traj.goal, "*", color=GOAL_COLOR, ms=12)
    n_ped = traj.peds.shape[1] if traj.peds.ndim == 3 else 0
    peds = [
        ax.add_patch(CirclePatch((0, 0), traj.ped_radius[j], color=PED_COLOR, alpha=0.8))
        for j in range(n_ped)
    ]
    robot = ax.add_patch(CirclePatch(traj.robot[0, :2], traj.robot_radius, color=ROBOT_COLOR))
    (trail,) = ax.plot([], [], color=ROBOT_COLOR, lw=1.5)
    label = ax.set_title(title)

    def frame(k: int) -> None:
        t = traj.ped_t[k]
        i = int(np.searchsorted(traj.t, t - 1e-9))
        i = min(i, len(traj.t) - 1)
        for j, patch in enumerate(peds):
            patch.set_visible(bool(traj.ped_active[k, j]))
            patch.center = tuple(traj.peds[k, j])
        robot.center = tuple(traj.robot[i, :2])
        trail.set_data(traj.robot[: i + 1, 0], traj.robot[: i + 1, 1])
        label.set_text(f"{title}  t = {t:4.1f} s" if title else f"t = {t:4.1f} s")

    canvas = fig.canvas
    if fmt == "mp4":
        writer = animation.FFMpegWriter(fps=fps)

        def write_mp4(tmp: str) -> None:
            with writer.saving(fig, tmp, dpi=80):
                for k in range(len(traj.ped_t)):
                    frame(k)
                    writer.grab_frame()

        return _atomic(path, write_mp4)
    from PIL import Image

    # Blitting: the static background (axes, ticks, obstacles) is drawn once; each frame
    # restores it and draws only the moving artists.
    fig.set_dpi(80)
    moving = [*peds, robot, trail, label]
    for a in moving:
        a.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in range(len(traj.ped_t)):
        frame(k)
        canvas.restore_region(background)
        for a in moving:
            if a.get_visible():
                ax.draw_artist(a)
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=64))
    ms = int(round(1000.0 / fps))
    return _atomic(
        path,
        lambda tmp: images[0].save(
            tmp, format="GIF", save_all=True, append_images=images[1:], duration=ms, loop=0
        ),
    )
