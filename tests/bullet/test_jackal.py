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


def test_sphere_tyres_touch_the_floor_and_the_wheel_cylinders_the_rest(facts):
    """Sphere tyre contacts: each wheel link collides as a sphere of the wheel's radius with
    the floor only; the URDF's wheel cylinders ride on the base and meet everything else."""
    # without products of inertia the base's inertial frame is base_link's axes at the CoM
    sph = read_urdf(jackal_urdf_path(), products_of_inertia=False, sphere_wheels=True)
    assert sph.sphere_wheels and not facts.sphere_wheels
    assert (sph.radius_m, sph.lumped_mass_kg) == (facts.radius_m, facts.lumped_mass_kg)
    c = pb.connect(pb.DIRECT)
    try:
        body = JackalBody(c, sph, wheel_friction=0.5, base_height_m=0.0635)
        base = pb.getCollisionShapeData(body.body, -1, physicsClientId=c)
        cylinders = sorted(
            tuple(round(v, 6) for v in d[5]) for d in base if d[2] == pb.GEOM_CYLINDER
        )
        com = np.array(sph.lumped_com)  # PyBullet reports shapes in the inertial frame
        expect = sorted(tuple(round(v, 6) for v in np.array(w.xyz) - com) for w in sph.wheels)
        assert cylinders == expect
        for d in base:
            if d[2] == pb.GEOM_CYLINDER:
                assert d[3][:2] == pytest.approx((0.040, 0.098))  # (length, radius)
        for j in body.wheel_joints:
            (shape,) = pb.getCollisionShapeData(body.body, j, physicsClientId=c)
            assert shape[2] == pb.GEOM_SPHERE and shape[3][0] == pytest.approx(0.098)
    finally:
        pb.disconnect(c)


def test_sphere_tyres_need_a_wheel_that_turns_about_its_cylinder(tmp_path):
    text = jackal_urdf_path().read_text()
    wheel = '<collision>\n      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>'
    assert wheel in text
    path = tmp_path / "eccentric.urdf"
    path.write_text(text.replace(wheel, wheel.replace('"0 0 0"', '"0 0 0.01"'), 1))
    read_urdf(path)  # fine with cylinder contacts
    with pytest.raises(BulletWorldError, match="does not turn about its own axis") as e:
        read_urdf(path, sphere_wheels=True)
    assert str(e.value).startswith(str(path)) and "\n" not in str(e.value)


@pytest.mark.parametrize("contact", ["sphere", "cylinder"])
def test_a_box_at_the_wheel_only_is_a_contact_of_the_robot(kit, contact):
    """A box that overlaps a front wheel but not the chassis touches the robot in both modes;
    with sphere tyres the contact is the base's wheel cylinder, never the tyre."""
    from ssw.bullet import BulletConfig
    from ssw.bullet.jackal import GROUP_RAY, GROUP_ROBOT, GROUP_STATIC

    with World(laser=kit.exact, config=BulletConfig(wheel_contact=contact)) as w:
        w.load(kit.empty(), kit.rng())
        c = w.client
        # wheel outer face at y = 0.2078, chassis side at y = 0.155: a box from 0.19 to 0.25
        shape = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=(0.05, 0.03, 0.05), physicsClientId=c
        )
        box = pb.createMultiBody(0.0, shape, basePosition=(0.131, 0.22, 0.1), physicsClientId=c)
        pb.setCollisionFilterGroupMask(
            box, -1, GROUP_STATIC, GROUP_ROBOT | GROUP_RAY, physicsClientId=c
        )
        pb.stepSimulation(physicsClientId=c)
        links = {
            cp[3]
            for cp in pb.getContactPoints(bodyA=w.body.body, bodyB=box, physicsClientId=c)
            if cp[8] < 1e-3
        }
        assert links, "no contact with the box at the wheel"
        if contact == "sphere":
            assert links == {-1}
        else:
            assert links <= set(w.body.wheel_joints)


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
