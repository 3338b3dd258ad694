"""The Jackal URDF: yourdfpy parse, published figures (DESIGN.md §4), agreement with ssw.robot,
the lumped PyBullet body, and clear errors for malformed input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pybullet as pb
import pytest

from ssw.bullet import BulletWorldError, World, check_model, read_urdf
from ssw.bullet.jackal import JackalBody
from ssw.robot import jackal, jackal_urdf_path


@pytest.fixture(scope="module")
def facts():
    return read_urdf(jackal_urdf_path())


def test_published_dimensions_and_masses(facts):
    size, centre = facts.boxes["chassis_link"]
    assert size == pytest.approx((0.420, 0.310, 0.184), abs=1e-12)
    assert centre == pytest.approx((0.0, 0.0, 0.092), abs=1e-12)
    assert facts.link_masses["base_link"] == pytest.approx(16.523)
    assert facts.link_masses["laser_mount_link"] == pytest.approx(0.37)
    assert len(facts.wheels) == 4
    for w in facts.wheels:
        assert (w.radius_m, w.width_m, w.mass_kg) == pytest.approx((0.098, 0.040, 0.477))
        assert (abs(w.xyz[0]), abs(w.xyz[1]), w.xyz[2]) == pytest.approx((0.131, 0.1878, 0.0345))
        assert w.left == (w.xyz[1] > 0)
    assert sum(w.left for w in facts.wheels) == 2
    assert facts.total_mass_kg == pytest.approx(16.523 + 0.37 + 4 * 0.477)
    # laser focal point 0.30 m above the ground: 0.2365 above base_link (0.0635 above ground)
    assert facts.laser_T[:3, 3] == pytest.approx((0.12, 0.0, 0.2365), abs=1e-12)
    assert facts.laser_T[:3, :3] == pytest.approx(np.eye(3), abs=1e-12)


def test_yourdfpy_agrees_with_ssw_robot(facts):
    model = jackal()
    # r_i = the corner of a wheel: hypot(0.131 + 0.098, 0.1878 + 0.020)
    assert facts.radius_m == pytest.approx(math.hypot(0.229, 0.2078), abs=1e-5)
    assert facts.radius_m == pytest.approx(model.radius_m, abs=1e-5)
    assert tuple(facts.laser_T[:3, 3]) == pytest.approx(model.laser_xyz, abs=1e-12)
    assert model.wheel_radius_m == pytest.approx(0.098)
    assert model.wheel_separation_m == pytest.approx(2 * 0.1878)
    assert model.base_height_m == pytest.approx(0.098 - 0.0345)
    check_model(facts, model)  # does not raise


def test_model_mismatch_is_a_one_line_error(facts):
    bad = dataclasses.replace(jackal(), radius_m=0.35)
    with pytest.raises(BulletWorldError, match=r"footprint radius r_i .* 0\.350000 m in the") as e:
        check_model(facts, bad)
    assert "\n" not in str(e.value)


def test_lumped_body_keeps_masses_and_centres_of_mass(facts):
    # chassis_link, front_mount and laser (massless frames) are lumped into base_link; the
    # laser mount (its box is cut by the laser plane) stays a fixed link of its own
    assert facts.separate_links == ("laser_mount_link",)
    assert facts.lumped_mass_kg == pytest.approx(16.523)
    assert facts.lumped_com == pytest.approx((0.012, 0.002, 0.067), abs=1e-12)
    # the mount box (0.06 m square) grown by Bullet's 0.02 m broadphase pad, from the laser
    assert facts.laser_reach_m == pytest.approx(math.hypot(0.05, 0.05))
    c = pb.connect(pb.DIRECT)
    try:
        body = JackalBody(c, facts, wheel_friction=0.5, base_height_m=0.0635)
        n = pb.getNumJoints(body.body, physicsClientId=c)
        names = [pb.getJointInfo(body.body, j, physicsClientId=c)[1].decode() for j in range(n)]
        assert sorted(names) == sorted([w.joint for w in facts.wheels] + ["laser_mount_joint"])
        info = pb.getDynamicsInfo(body.body, -1, physicsClientId=c)
        assert info[0] == pytest.approx(16.523)
        assert info[3] == pytest.approx((0.012, 0.002, 0.067), abs=1e-9)  # origin kept
        mount = pb.getDynamicsInfo(body.body, names.index("laser_mount_joint"), physicsClientId=c)
        assert mount[0] == pytest.approx(0.37) and mount[3] == pytest.approx((0, 0, 0.0435))
        assert body.mass_kg == pytest.approx(facts.total_mass_kg)
        body.reset(1.0, -2.0, 0.7)
        (x, y, th), (v, w), p, R = body.read()
        assert (x, y, th) == pytest.approx((1.0, -2.0, 0.7), abs=1e-6)
        assert p[2] == pytest.approx(0.0635, abs=1e-6)
        assert (v, w) == (0.0, 0.0)
    finally:
        pb.disconnect(c)


def test_missing_urdf_is_a_one_line_error(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(BulletWorldError, match="nope.urdf: no such URDF file") as e:
        World(urdf=missing)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<robot><link>", "not a valid URDF"),
        ('<robot name="r"><link name="a"/></robot>', "no laser link named 'laser'"),
        (
            '<robot name="r"><link name="base_link"><collision><geometry><box size="1 1 1"/>'
            '</geometry></collision></link><link name="laser"/><joint name="j" type="fixed">'
            '<parent link="base_link"/><child link="laser"/></joint></robot>',
            "need wheels",
        ),
    ],
)
def test_malformed_urdf_is_a_one_line_error(tmp_path, text, message):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(BulletWorldError, match=message) as e:
        read_urdf(path)
    assert str(e.value).startswith(str(path)) and "\n" not in str(e.value)
