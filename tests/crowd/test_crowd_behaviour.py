"""ssw.crowd.Crowd: ORCA crowds keep apart, reach goals, respect obstacles and follow the Scene."""

from __future__ import annotations

import numpy as np
import pytest

from ssw.crowd import Crowd, OrcaParams
from ssw.geometry.shapes import StaticMap
from ssw.scene import Box, Circle, PedestrianSpec, RobotSpec, Scene, Wall

DT = 0.05


def _scene(peds, obstacles=()) -> Scene:
    return Scene(
        robot=RobotSpec(start=(9.0, 9.0, 0.0), goal=(9.5, 9.5)),
        obstacles=tuple(obstacles),
        pedestrians=tuple(peds),
    )


def _jittered_circle(n: int, radius: float, jitter: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ang = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.c_[radius * np.cos(ang), radius * np.sin(ang)] + rng.uniform(-jitter, jitter, (n, 2))


def _min_gap(crowd: Crowd) -> float:
    """Smallest centre distance minus the sum of radii over all pairs [m] (negative: overlap)."""
    p, r = crowd.positions, crowd.radii
    d = np.linalg.norm(p[:, None] - p[None], axis=-1) - (r[:, None] + r[None])
    d[np.diag_indices(len(p))] = np.inf
    return float(d.min())


def test_head_on_pair_passes_without_overlap():
    # A 2 cm lateral offset: an exactly symmetric head-on pair deadlocks in ORCA (DESIGN §5).
    starts = np.array([[-4.0, 0.01], [4.0, -0.01]])
    goals = np.array([[4.0, 0.01], [-4.0, -0.01]])
    crowd = Crowd.from_arrays(starts, goals, 0.3, 1.0)
    worst, max_lateral = np.inf, 0.0
    for _ in range(int(20.0 / DT)):
        crowd.step(DT)
        worst = min(worst, _min_gap(crowd))
        max_lateral = max(max_lateral, float(np.abs(crowd.positions[:, 1]).max()))
        if crowd.finished.all():
            break
    assert worst >= -0.01
    assert max_lateral > 0.1  # they stepped aside rather than going through each other
    assert crowd.finished.all()
    assert np.all(np.linalg.norm(crowd.positions - goals, axis=1) <= crowd.params.arrival_m)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eight_on_jittered_circle_reach_antipodes(seed):
    starts = _jittered_circle(8, 4.0, 0.1, seed)
    crowd = Crowd.from_arrays(starts, -starts, 0.3, 1.0)
    worst = np.inf
    while crowd.t < 40.0 and not crowd.finished.all():
        crowd.step(DT)
        worst = min(worst, _min_gap(crowd))
    assert worst >= -0.01
    assert crowd.finished.all()
    assert np.linalg.norm(crowd.positions + starts, axis=1).max() <= 0.3


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_twelve_among_four_squares_never_enter_them(seed):
    squares = [Box((x, y), (1.5, 1.5)) for x in (-1.5, 1.5) for y in (-1.5, 1.5)]
    smap = StaticMap.from_obstacles(squares)
    starts = _jittered_circle(12, 5.0, 0.1, seed)
    crowd = Crowd.from_arrays(starts, -starts, 0.3, 1.0, static_map=smap)
    worst = np.inf
    for _ in range(int(30.0 / DT)):
        crowd.step(DT)
        worst = min(worst, float((smap.signed_distance(crowd.positions) - crowd.radii).min()))
    assert worst >= -0.01
    # Most made it through the blocks (ORCA is local: some may stay stuck behind a block).
    assert np.median(np.linalg.norm(crowd.positions + starts, axis=1)) < 1.0


def test_preferred_velocity_above_max_speed_is_projected_onto_the_max_speed_circle():
    starts = np.array([[0.0, 0.0], [0.0, 3.0], [6.0, 1.5]])
    goals = np.array([[10.0, 0.0], [10.0, 3.0], [-4.0, 1.5]])
    crowd = Crowd.from_arrays(starts, goals, 0.3, pref_speeds=2.0, max_speeds=[1.0, 0.7, 1.2])
    vmax = np.array([1.0, 0.7, 1.2])
    for _ in range(100):
        crowd.step(DT)
        assert np.all(np.linalg.norm(crowd.velocities, axis=1) <= vmax + 1e-9)
    # A free agent walks at exactly its max speed (the projection), not at 0 and not above.
    free = Crowd.from_arrays([[0.0, 0.0]], [[10.0, 0.0]], 0.3, pref_speeds=2.0, max_speeds=1.0)
    free.step(DT)
    np.testing.assert_allclose(free.velocities[0], [1.0, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(free.positions[0], [DT, 0.0], rtol=0, atol=1e-12)


def test_speed_is_min_of_preferred_speed_and_distance():
    crowd = Crowd.from_arrays(
        [[0.0, 0.0]], [[0.5, 0.0]], 0.3, 1.0, params=OrcaParams(arrival_m=0.01)
    )
    crowd.step(DT)  # distance 0.5 < pref speed 1.0: speed 0.5
    np.testing.assert_allclose(crowd.velocities[0], [0.5, 0.0], atol=1e-12)
    crowd.step(DT)  # distance 0.475
    np.testing.assert_allclose(crowd.velocities[0], [0.475, 0.0], atol=1e-12)


def test_paused_pedestrian_stays_exactly_still_and_others_avoid_it():
    # A walks right and pauses on B's path during [1.0, 6.0) s; B walks straight at it.
    a = PedestrianSpec(start=(-2.0, 0.0), waypoints=((6.0, 0.0),), pauses=((1.0, 5.0),))
    b = PedestrianSpec(start=(-1.0, 4.0), waypoints=((-1.0, -4.0),))
    crowd = Crowd(_scene([a, b]))
    while crowd.t < 1.0 - 1e-9:
        crowd.step(DT)
    frozen = crowd.positions[0].copy()
    worst = np.inf
    while crowd.t < 6.0 - 1e-9:
        crowd.step(DT)
        assert np.array_equal(crowd.positions[0], frozen)
        assert np.array_equal(crowd.velocities[0], [0.0, 0.0])
        assert crowd.standing[0] and not crowd.standing[1]
        worst = min(worst, _min_gap(crowd))
    assert worst >= -0.01
    assert crowd.positions[1, 1] < -0.6  # B got past the standing A ...
    assert abs(crowd.positions[1, 0] + 1.0) > 0.05  # ... by stepping aside
    crowd.step(DT)
    assert crowd.velocities[0, 0] > 0.5  # walking again after the pause
    assert crowd.positions[0, 0] > frozen[0]


def test_standing_pedestrian_is_avoided_with_full_responsibility():
    # B walks head-on at a standing A: B alone must clear the whole combined radius.
    a = PedestrianSpec(start=(0.0, 0.0), waypoints=((0.0, 0.0),))  # arrives at once, stands
    b = PedestrianSpec(start=(-4.0, 0.02), waypoints=((4.0, 0.0),))
    crowd = Crowd(_scene([a, b]))
    worst = np.inf
    for _ in range(int(12.0 / DT)):
        crowd.step(DT)
        worst = min(worst, _min_gap(crowd))
    assert crowd.finished[0] and np.array_equal(crowd.positions[0], [0.0, 0.0])
    assert worst >= -0.01
    assert crowd.finished[1]


def test_walk_in_is_absent_before_its_time():
    walker = PedestrianSpec(start=(-3.0, 0.0), waypoints=((3.0, 0.0),))
    late = PedestrianSpec(start=(0.0, 0.0), waypoints=((0.0, 3.0),), enter_time_s=2.0)
    crowd = Crowd(_scene([walker, late]))
    alone = Crowd(_scene([walker]))
    assert not crowd.active[1] and crowd.active[0]
    while crowd.t < 2.0 - 1e-9:
        crowd.step(DT)
        alone.step(DT)
        if crowd.t < 2.0 - 1e-9:
            assert not crowd.active[1]
        assert np.array_equal(crowd.positions[1], [0.0, 0.0])
        assert np.array_equal(crowd.velocities[1], [0.0, 0.0])
        # Invisible: the walker moves exactly as if it were alone, though it walks over the spot.
        assert np.array_equal(crowd.positions[0], alone.positions[0])
    assert crowd.active[1]  # present from t = 2.0 s on
    crowd.step(DT)
    assert crowd.positions[1, 1] > 0.0


def test_walk_in_waits_while_its_start_is_occupied():
    # A stands on B's start until t = 3 s (a pause), then walks off; B is due at t = 1 s.
    a = PedestrianSpec(
        start=(0.2, 0.0), waypoints=((4.0, 0.0),), pref_speed=1.0, pauses=((0.0, 3.0),)
    )
    b = PedestrianSpec(start=(0.0, 0.0), waypoints=((-3.0, 0.0),), enter_time_s=1.0)
    crowd = Crowd(_scene([a, b]))
    entered = None
    while crowd.t < 6.0 - 1e-9:
        crowd.step(DT)
        if crowd.active[1]:
            entered = crowd.t if entered is None else entered
            gap = np.linalg.norm(crowd.positions[0] - crowd.positions[1])
            assert gap >= crowd.radii.sum() - 1e-9  # never appears inside A
        elif entered is not None:
            raise AssertionError("a walk-in that entered left again")
    assert entered is not None and 3.0 < entered < 4.0  # soon after A walked off, not at 1 s
    crowd.reset()  # replays from the Scene's own enter times
    crowd.step(DT)
    assert not crowd.active[1]


def test_waypoints_loop_and_last_waypoint_stands():
    square = ((2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0))
    looper = PedestrianSpec(start=(0.0, 0.0), waypoints=square, loop=True)
    once = PedestrianSpec(start=(10.0, 0.0), waypoints=((12.0, 0.0), (12.0, 2.0)))
    crowd = Crowd(_scene([looper, once]))
    seen = [int(crowd.waypoint_index[0])]
    for _ in range(int(30.0 / DT)):
        crowd.step(DT)
        if crowd.waypoint_index[0] != seen[-1]:
            seen.append(int(crowd.waypoint_index[0]))
    assert seen[:9] == [0, 1, 2, 3, 0, 1, 2, 3, 0]
    assert not crowd.finished[0]
    assert crowd.finished[1] and crowd.waypoint_index[1] == 1
    assert np.linalg.norm(crowd.positions[1] - [12.0, 2.0]) <= crowd.params.arrival_m
    assert np.array_equal(crowd.velocities[1], [0.0, 0.0])


def _random_scene(seed: int) -> Scene:
    rng = np.random.default_rng(seed)
    peds = []
    for _ in range(10):
        start = tuple(rng.uniform(-4, 4, 2))
        wps = tuple(tuple(rng.uniform(-4, 4, 2)) for _ in range(3))
        pauses = ((float(rng.uniform(0, 5)), float(rng.uniform(0.5, 2))),)
        peds.append(
            PedestrianSpec(
                start=start,
                waypoints=wps,
                radius=float(rng.uniform(0.2, 0.35)),
                pref_speed=float(rng.uniform(0.5, 1.5)),
                loop=bool(rng.integers(2)),
                enter_time_s=float(rng.choice([0.0, rng.uniform(0, 3)])),
                pauses=pauses,
            )
        )
    obstacles = [
        Box((0.0, 0.0), (1.0, 0.6), 0.3),
        Circle((2.5, 2.5), 0.5),
        Wall((-3, 3), (-1, 4), 0.0),
    ]
    return _scene(peds, obstacles)


def test_identical_runs_repeat_bitwise():
    scene = _random_scene(7)
    runs = []
    for _ in range(2):
        crowd = Crowd(scene)
        traj = []
        for _ in range(200):
            crowd.step(DT)
            traj.append(np.concatenate([crowd.positions.ravel(), crowd.velocities.ravel()]))
        runs.append(np.array(traj))
        crowd.reset()
        assert crowd.t == 0.0
        again = []
        for _ in range(200):
            crowd.step(DT)
            again.append(np.concatenate([crowd.positions.ravel(), crowd.velocities.ravel()]))
        runs.append(np.array(again))
    for r in runs[1:]:
        assert np.array_equal(r, runs[0])
    assert np.abs(runs[0][-1] - runs[0][0]).max() > 1.0  # it did move


@pytest.mark.parametrize("offset", [0.05, 0.3, -0.2])
def test_circle_obstacle_is_not_penetrated(offset):
    smap = StaticMap.from_obstacles([Circle((0.0, 0.0), 1.0)])
    crowd = Crowd.from_arrays([[-4.0, offset]], [[4.0, 0.0]], 0.3, 1.0, static_map=smap)
    worst = np.inf
    for _ in range(int(20.0 / DT)):
        crowd.step(DT)
        worst = min(worst, float(smap.signed_distance(crowd.positions)[0] - 0.3))
    assert worst >= -0.01
    assert worst < 0.05  # it went round the disc closely, as ORCA does, not far away
    assert crowd.finished[0]


def test_scene_circle_obstacle_and_crowd_through_a_scene():
    peds = [
        PedestrianSpec(start=(-4.0, 0.3 * k), waypoints=((4.0, 1.0 * k),), radius=0.25)
        for k in (-1, 0, 1)
    ]
    scene = _scene(peds, [Circle((0.0, 0.0), 0.8)])
    smap = StaticMap.from_obstacles(scene.obstacles)
    crowd = Crowd(scene)
    worst = np.inf
    for _ in range(int(25.0 / DT)):
        crowd.step(DT)
        worst = min(worst, float((smap.signed_distance(crowd.positions) - crowd.radii).min()))
    assert worst >= -0.01
    assert crowd.finished.all()


@pytest.mark.parametrize("thickness", [0.0, 0.2])
def test_wall_is_not_crossed(thickness):
    wall = Wall((-2.0, 0.0), (2.0, 0.0), thickness)
    smap = StaticMap.from_obstacles([wall])
    crowd = Crowd.from_arrays([[0.0, -3.0]], [[2.5, 3.0]], 0.3, 1.0, static_map=smap)
    worst = np.inf
    prev = crowd.positions[0].copy()
    for _ in range(int(20.0 / DT)):
        crowd.step(DT)
        cur = crowd.positions[0].copy()
        worst = min(worst, float(smap.signed_distance(cur[None])[0] - 0.3))
        if prev[1] < 0.0 <= cur[1]:  # crossing the wall's line: only beyond its end
            x_cross = prev[0] + (cur[0] - prev[0]) * (0.0 - prev[1]) / (cur[1] - prev[1])
            assert x_cross > 2.0 + 0.3 - 0.01
        prev = cur
    assert worst >= -0.01
    assert crowd.finished[0]  # went round the end


def test_thin_wall_blocks_a_goal_straight_behind_it():
    smap = StaticMap.from_obstacles([Wall((-2.0, 0.0), (2.0, 0.0), 0.0)])
    crowd = Crowd.from_arrays([[0.0, -3.0]], [[0.0, 3.0]], 0.3, 1.0, static_map=smap)
    ys = []
    for _ in range(int(20.0 / DT)):
        crowd.step(DT)
        ys.append(crowd.positions[0, 1])
    # ORCA is local: it closes in on the wall ever more slowly (time_horizon_obst) and stays.
    assert max(ys) <= -0.3 + 0.01
    assert np.all(np.diff(ys) >= 0.0)
    assert ys[-1] > -0.4


def test_empty_crowd_and_time():
    crowd = Crowd(_scene([]))
    for _ in range(3):
        crowd.step(DT)
    assert crowd.positions.shape == (0, 2) and crowd.active.shape == (0,)
    assert crowd.t == pytest.approx(3 * DT, abs=1e-15)


def test_public_arrays_and_scene_fields():
    peds = [
        PedestrianSpec(start=(1.0, 2.0), waypoints=((3.0, 2.0),), radius=0.25, pref_speed=0.8),
        PedestrianSpec(
            start=(-1.0, -2.0), waypoints=((-3.0, -2.0),), radius=0.35, enter_time_s=1.0
        ),
    ]
    crowd = Crowd(_scene(peds))
    assert crowd.positions.dtype == np.float64 and crowd.positions.shape == (2, 2)
    np.testing.assert_array_equal(crowd.radii, [0.25, 0.35])
    np.testing.assert_array_equal(crowd.active, [True, False])
    crowd.step(DT)
    np.testing.assert_allclose(crowd.velocities[0], [0.8, 0.0], atol=1e-12)
    np.testing.assert_allclose(crowd.positions[0], [1.0 + 0.8 * DT, 2.0], atol=1e-12)


def test_params_are_validated():
    with pytest.raises(ValueError, match="time_horizon"):
        OrcaParams(time_horizon=0.0)
    with pytest.raises(ValueError, match="max_neighbors"):
        OrcaParams(max_neighbors=-1)
    with pytest.raises(ValueError, match="neighbor_dist"):
        OrcaParams(neighbor_dist=float("nan"))


def test_step_rejects_a_non_positive_dt():
    crowd = Crowd.from_arrays([[0.0, 0.0]], [[1.0, 0.0]])
    with pytest.raises(ValueError, match="dt"):
        crowd.step(0.0)
    assert crowd.t == 0.0 and np.array_equal(crowd.positions, [[0.0, 0.0]])
