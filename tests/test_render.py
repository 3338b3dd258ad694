"""Plots and videos: bars carry the values and intervals, trajectories the positions."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from ssw.eval.records import Trajectory
from ssw.metrics import Estimate
from ssw.render import (
    PED_COLOR,
    ROBOT_COLOR,
    episode_video,
    grouped_bar_figure,
    save_figure,
    trajectory_figure,
    video_formats,
)
from ssw.scene import Box, Circle, RobotSpec, Scene


def _traj(n_steps: int = 20, n_ped: int = 2, stride: int = 2) -> Trajectory:
    t = np.arange(n_steps + 1) * 0.05
    robot = np.stack([t, 0.1 * t, np.zeros_like(t)], axis=1)
    pt = t[::stride]
    peds = np.stack([np.stack([2.0 - pt, 1.0 + j + 0 * pt], axis=1) for j in range(n_ped)], axis=1)
    active = np.ones((len(pt), n_ped), dtype=bool)
    active[: len(pt) // 2, -1] = False  # a walk-in
    return Trajectory(
        t=t,
        robot=robot,
        ped_t=pt,
        peds=peds,
        ped_active=active,
        ped_radius=np.full(n_ped, 0.3),
        goal=np.array([1.0, 0.1]),
        robot_radius=0.309,
    )


def _scene() -> Scene:
    return Scene(
        robot=RobotSpec(start=(0.0, 0.0, 0.0), goal=(1.0, 0.1)),
        obstacles=(
            Circle(center=(0.5, -1.0), radius=0.2),
            Box(center=(1.5, -1.0), size=(0.4, 0.2)),
        ),
    )


def test_grouped_bars_carry_values_and_asymmetric_intervals(tmp_path):
    groups, methods = ["a", "b"], ["m1", "m2"]
    vals = {
        ("a", "m1"): Estimate(0.5, 0.3, 0.9, 10),
        ("a", "m2"): Estimate(0.2, 0.1, 0.25, 10),
        ("b", "m1"): Estimate(1.0, 0.7, 1.0, 10),
    }
    fig = grouped_bar_figure(groups, methods, [("success [%]", vals, 100.0, (0, 105))])
    ax = fig.axes[0]
    heights = [p.get_height() for p in ax.patches]
    # bars are drawn method by method: m1 (a, b), then m2 (a, b: missing -> NaN)
    assert heights[:3] == pytest.approx([50.0, 100.0, 20.0])
    assert np.isnan(heights[3])
    # error bars: the first ErrorbarContainer is m1's; its vertical segments span lo..hi
    errs = [c for c in ax.containers if type(c).__name__ == "ErrorbarContainer"]
    segs = errs[0].lines[2][0].get_segments()
    spans = sorted((round(s[0][1], 6), round(s[1][1], 6)) for s in segs)
    assert spans == [(30.0, 90.0), (70.0, 100.0)]
    assert [t.get_text() for t in ax.get_xticklabels()] == groups
    out = save_figure(fig, tmp_path / "figs" / "bars.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.parent.iterdir()) == ["bars.png"]  # no temp left


def test_trajectory_figure_robot_orange_pedestrians_blue(tmp_path):
    traj = _traj()
    fig = trajectory_figure([(traj, _scene(), "ep 0"), (traj, None, "ep 1")], ncols=2)
    ax = fig.axes[0]
    lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1]
    robot = [ln for ln in lines if to_rgba(ln.get_color()) == to_rgba(ROBOT_COLOR)]
    peds = [ln for ln in lines if to_rgba(ln.get_color()) == to_rgba(PED_COLOR)]
    assert len(robot) == 1 and len(peds) == 2
    np.testing.assert_allclose(robot[0].get_xydata(), traj.robot[:, :2])
    # the walk-in's line starts where it became active
    walk_in = [ln for ln in peds if len(ln.get_xdata()) < len(traj.ped_t)]
    assert len(walk_in) == 1
    np.testing.assert_allclose(walk_in[0].get_xydata(), traj.peds[traj.ped_active[:, 1], 1])
    assert ax.get_title() == "ep 0"
    save_figure(fig, tmp_path / "traj.png")
    assert (tmp_path / "traj.png").stat().st_size > 1000


def test_gif_video_has_one_frame_per_pedestrian_sample(tmp_path):
    from PIL import Image

    traj = _traj(n_steps=10, stride=2)
    out = episode_video(traj, _scene(), tmp_path / "ep.gif", fps=10)
    with Image.open(out) as im:
        assert im.n_frames == len(traj.ped_t) == 6
    with pytest.raises(ValueError, match="gif or .mp4"):
        episode_video(traj, None, tmp_path / "ep.avi")


def test_mp4_without_ffmpeg_fails_with_a_clear_message(tmp_path):
    if "mp4" in video_formats():
        pytest.skip("ffmpeg is installed here: mp4 works")
    with pytest.raises(RuntimeError, match="ffmpeg"):
        episode_video(_traj(), None, tmp_path / "ep.mp4")
