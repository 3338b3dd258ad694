"""ssw-ros-node: helpers, and an integration test against a real roscore (skipped without ROS).

The integration test starts ``roscore`` on a free loopback port, the node (greedy policy, goal
from the ``~goal`` parameter) and a driver (tests/deploy/ros_driver.py) that publishes a
720-beam scan and odometry and records /cmd_vel; every process is started in its own session
and its process group is ended in ``finally``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ssw.deploy.ros_node import ROS_DIST_PACKAGES, goal_in_odom, yaw_of

HERE = Path(__file__).resolve().parent


def _quat(yaw: float) -> SimpleNamespace:
    return SimpleNamespace(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0, math.pi - 1e-9])
def test_yaw_of_quaternion(yaw):
    assert yaw_of(_quat(yaw)) == pytest.approx(yaw, abs=1e-9)


def test_goal_frames():
    pose = np.array([1.0, 2.0, math.pi / 2])
    assert goal_in_odom((3.0, 4.0), "odom", "odom", "base_link", None) == (3.0, 4.0)
    assert goal_in_odom((3.0, 4.0), "", "odom", "base_link", None) == (3.0, 4.0)
    # 2 m ahead of a robot at (1, 2) facing +y is (1, 4); 1 m to its left is (0, 2).
    assert goal_in_odom((2.0, 0.0), "base_link", "odom", "base_link", pose) == pytest.approx(
        (1.0, 4.0)
    )
    assert goal_in_odom((0.0, 1.0), "/base_link", "odom", "base_link", pose) == pytest.approx(
        (0.0, 2.0)
    )
    assert goal_in_odom((2.0, 0.0), "base_link", "odom", "base_link", None) is None
    assert goal_in_odom((2.0, 0.0), "map", "odom", "base_link", pose) is None


def _ros_missing() -> str | None:
    if shutil.which("roscore") is None:
        return "roscore not found (apt-get install ros-core)"
    if (
        importlib.util.find_spec("rospy") is None
        and not (Path(ROS_DIST_PACKAGES) / "rospy" / "__init__.py").is_file()
    ):
        return f"rospy not found on sys.path nor in {ROS_DIST_PACKAGES} (apt-get install python3-rospy)"
    for pkg in ("sensor_msgs", "geometry_msgs", "nav_msgs"):
        if importlib.util.find_spec(pkg) is None and not (Path(ROS_DIST_PACKAGES) / pkg).is_dir():
            return f"{pkg} not found (apt-get install python3-{pkg.replace('_', '-')})"
    return None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_master(uri: str, proc: subprocess.Popen, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"roscore exited with {proc.returncode}")
        with contextlib.suppress(OSError):
            code, _, _ = xmlrpc.client.ServerProxy(uri).getPid("/ssw_test")
            if code == 1:
                return
        time.sleep(0.2)
    raise RuntimeError(f"roscore did not come up at {uri} within {timeout_s} s")


def _end(proc: subprocess.Popen) -> None:
    """End a process started with start_new_session=True, and its process group."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=8)
        except subprocess.TimeoutExpired:
            pass
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)  # children (rosmaster, rosout) of the group
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=5)


# .ci/run sets SSW_REQUIRE_ROS=1 once its apt-get install of ROS succeeded: there a missing
# piece of ROS is a failure, not a skip, so a green CI means this test ran.
_REQUIRE_ROS = os.environ.get("SSW_REQUIRE_ROS") == "1"


@pytest.mark.skipif(not _REQUIRE_ROS and _ros_missing() is not None, reason=str(_ros_missing()))
def test_node_publishes_twist_from_scan_odometry_and_goal(tmp_path):
    missing = _ros_missing()
    assert missing is None, f"SSW_REQUIRE_ROS=1 but {missing}"
    port = _free_port()
    uri = f"http://127.0.0.1:{port}"
    env = dict(os.environ)
    env.update(
        ROS_MASTER_URI=uri,
        ROS_IP="127.0.0.1",
        ROS_HOME=str(tmp_path),
        ROS_LOG_DIR=str(tmp_path / "log"),
        PYTHONUNBUFFERED="1",
    )
    env.pop("ROS_HOSTNAME", None)
    procs: list[subprocess.Popen] = []
    logs = {name: open(tmp_path / f"{name}.log", "w") for name in ("roscore", "node")}  # noqa: SIM115
    try:
        core = subprocess.Popen(
            ["roscore", "-p", str(port)],
            env=env,
            stdout=logs["roscore"],
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        procs.append(core)
        _wait_master(uri, core, 30.0)
        node = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "ssw.deploy.ros_node",
                "_policy:=greedy",
                "_goal:=[3.0, 0.0]",
            ],
            env=env,
            stdout=logs["node"],
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        procs.append(node)
        driver = subprocess.Popen(
            [sys.executable, str(HERE / "ros_driver.py")],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        procs.append(driver)
        out, err = driver.communicate(timeout=50)
        for f in logs.values():
            f.flush()
        node_log = (tmp_path / "node.log").read_text()
        assert driver.returncode == 0, (
            f"driver failed:\n{out[-2000:]}\n{err[-2000:]}\nnode:\n{node_log[-2000:]}"
        )
    finally:
        for p in reversed(procs):
            _end(p)
        for f in logs.values():
            f.close()
    assert all(p.poll() is not None for p in procs)
    phases = json.loads(out)["phases"]

    # Goal 3 m straight ahead in free space (greedy policy): full cruise speed, no turn.
    param = np.array(phases["param"])
    # The node commands zero until its first scan and odometry have arrived (by design; the
    # driver starts publishing them as it starts listening), so a leading zero Twist or two
    # is the startup race, not a fault.
    first = int(np.argmax(param[:, 1] != 0.0)) if len(param) else 0
    assert first <= 5 and np.all(param[:first, 1:] == 0.0), param[:5]
    param = param[first:]
    assert len(param) >= 15, f"expected ~24 Twists at 20 Hz in 1.2 s, got {len(param)}"
    assert np.all(param[:, 1] == pytest.approx(1.0)) and np.all(np.abs(param[:, 2]) < 1e-6)
    # ~20 Hz: median spacing 0.05 s.
    assert np.median(np.diff(param[:, 0])) == pytest.approx(0.05, abs=0.01)

    # Goal 3 m to the left (PoseStamped in base_link): turn in place to the left (k_p * pi/2,
    # clipped to 4 rad/s), after the message has arrived.
    left = np.array(phases["left"])
    late = left[left[:, 0] > 0.3]
    assert np.all(late[:, 1] == 0.0)
    assert np.all(late[:, 2] == pytest.approx(2.5 * math.atan2(3.0, 0.0), abs=0.05))

    # Scans stop: zero command once the newest scan is > 0.25 s old, and Twists keep coming.
    stale = np.array(phases["stale"])
    after = stale[stale[:, 0] > 0.25 + 0.1]
    assert len(after) >= 10
    assert np.all(after[:, 1:] == 0.0)
