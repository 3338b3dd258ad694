"""``ssw-ros-node``: a trained policy on a ROS 1 robot (the Jackal), around ``PolicyRunner``.

Subscribes to a ``sensor_msgs/LaserScan`` (``~scan_topic``, default ``/front/scan``) and a
``nav_msgs/Odometry`` (``~odom_topic``, ``/odometry/filtered``), takes the goal from a
``geometry_msgs/PoseStamped`` topic (``~goal_topic``, ``/ssw/goal``) or the ``~goal``
parameter ([x, y] in the odometry frame), and publishes ``geometry_msgs/Twist`` on
``~cmd_topic`` (``/cmd_vel``) at ``~rate_hz`` (20). The command is zero without a goal, at the
goal, and when the scan or the odometry is older than ``~stale_after_s`` (0.25 s); on shutdown
a zero command is sent.

Parameters (private, ``_name:=value`` on the command line):

- ``~policy``: a shipped policy name (``social``, ``ego``, baselines such as ``greedy``), a DDPG
  checkpoint path, or a file written by ``ssw export`` (``.ts`` / ``.torchscript`` /
  ``.onnx``; the robot then needs no training code) (default ``social``);
- ``~laser_yaw_rad``: the scanner's yaw on the robot (0); ``~below_min``: ``min`` or ``max``
  (ssw.deploy.scan_adapter); ``~stale_after_s``; ``~rate_hz``; ``~goal``; the topics;
  ``~threads``: torch threads for a learned policy (1; the actor takes ~0.1 ms on one core).

Goals: a PoseStamped in the odometry frame (its ``frame_id`` equals the odometry's
``header.frame_id``, or is empty) is used as is; one in the robot frame (the odometry's
``child_frame_id``, e.g. ``base_link``) is turned into the odometry frame with the newest
odometry pose. Other frames are rejected with a warning (this node does not use tf).

Time: scans and odometry are stamped with their header stamps (the receipt time when a stamp
is zero) and ``step`` runs at ``rospy.get_time()``, so all share the ROS clock (sim time too).

ROS 1 from Debian (``ros-core python3-rospy python3-sensor-msgs python3-geometry-msgs
python3-nav-msgs``) installs rospy for Debian's ``/usr/bin/python3``, in
``/usr/lib/python3/dist-packages``. When ``import rospy`` fails, that directory is APPENDED to
``sys.path`` (so this environment's own packages - numpy, torch - keep precedence); it works
when this interpreter has the same Python minor version as Debian's (3.11 on bookworm).
"""

from __future__ import annotations

import logging
import math
import os
import sys
import threading
from types import SimpleNamespace
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

#: Where Debian's python3-rospy and the message packages live.
ROS_DIST_PACKAGES = "/usr/lib/python3/dist-packages"
#: Suffixes of files written by ``ssw export``.
EXPORTED_SUFFIXES = (".ts", ".torchscript", ".onnx")


class RosUnavailableError(ImportError):
    """rospy or the message packages cannot be imported."""


def import_ros() -> SimpleNamespace:
    """rospy and the message classes; appends ``ROS_DIST_PACKAGES`` to sys.path if needed."""
    try:
        import rospy  # noqa: F401
    except ImportError:
        if os.path.isdir(ROS_DIST_PACKAGES) and ROS_DIST_PACKAGES not in sys.path:
            sys.path.append(ROS_DIST_PACKAGES)
    try:
        import rospy
        from geometry_msgs.msg import PoseStamped, Twist
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import LaserScan
    except ImportError as e:
        raise RosUnavailableError(
            "ROS 1 is not available: install ros-core python3-rospy python3-sensor-msgs "
            f"python3-geometry-msgs python3-nav-msgs (apt) or source a ROS setup: {e}"
        ) from e
    return SimpleNamespace(
        rospy=rospy, LaserScan=LaserScan, Odometry=Odometry, Twist=Twist, PoseStamped=PoseStamped
    )


def yaw_of(q: Any) -> float:
    """Yaw [rad] of a quaternion (x, y, z, w fields) about z."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def load_policy(spec: str, robot: Any = None) -> Any:
    """A Policy from ``~policy``: an exported actor file, a name or a checkpoint path."""
    if spec.lower().endswith(EXPORTED_SUFFIXES):
        from ssw.deploy.export import ExportedPolicy

        return ExportedPolicy(spec, robot)
    from ssw.policies import make_policy

    return make_policy(spec)


def goal_in_odom(
    xy: tuple[float, float], frame: str, odom_frame: str, base_frame: str, pose: Any
) -> tuple[float, float] | None:
    """The goal (x, y) of ``frame`` in the odometry frame; None if the frame is unknown or a
    robot-frame goal comes before any odometry (``pose`` None)."""
    frame = frame.lstrip("/")
    if frame in ("", odom_frame.lstrip("/")):
        return float(xy[0]), float(xy[1])
    if base_frame and frame == base_frame.lstrip("/"):
        if pose is None:
            return None
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return pose[0] + c * xy[0] - s * xy[1], pose[1] + s * xy[0] + c * xy[1]
    return None


class RosPolicyNode:
    """The node's wiring: subscribers -> PolicyRunner -> a 20 Hz Twist publisher."""

    def __init__(self, ros: SimpleNamespace, runner: Any = None) -> None:
        from ssw.deploy.runner import PolicyRunner, RunnerConfig
        from ssw.deploy.scan_adapter import ScanAdapter
        from ssw.robot import jackal

        rospy = self.rospy = ros.rospy
        self.ros = ros
        p = rospy.get_param
        self.rate_hz = float(p("~rate_hz", 20.0))
        if runner is None:
            robot = jackal()
            policy = load_policy(str(p("~policy", "social")), robot)
            cfg = RunnerConfig(
                control_dt=1.0 / self.rate_hz, stale_after_s=float(p("~stale_after_s", 0.25))
            )
            adapter = ScanAdapter(
                yaw_offset_rad=float(p("~laser_yaw_rad", 0.0)),
                below_min=str(p("~below_min", "min")),
            )
            runner = PolicyRunner(policy, robot, adapter=adapter, config=cfg)
            if "torch" in sys.modules:  # a learned policy: a tiny net runs fastest on one thread
                sys.modules["torch"].set_num_threads(int(p("~threads", 1)))
        self.runner = runner
        self.lock = threading.Lock()
        self.odom_frame = ""
        self.base_frame = ""
        self.pose: np.ndarray | None = None
        self._pending_goal: tuple[tuple[float, float], str] | None = None
        goal = p("~goal", None)
        if goal is not None:
            if isinstance(goal, str):
                goal = [float(v) for v in goal.replace(",", " ").split()]
            if len(goal) != 2:
                raise ValueError(f"~goal must be [x, y], got {goal!r}")
            self.runner.set_goal(float(goal[0]), float(goal[1]))
            log.info("goal from ~goal: (%.2f, %.2f)", goal[0], goal[1])
        self.pub = rospy.Publisher(p("~cmd_topic", "/cmd_vel"), ros.Twist, queue_size=1)
        self.subs = [
            rospy.Subscriber(
                p("~scan_topic", "/front/scan"), ros.LaserScan, self.on_scan, queue_size=4
            ),
            rospy.Subscriber(
                p("~odom_topic", "/odometry/filtered"), ros.Odometry, self.on_odom, queue_size=8
            ),
            rospy.Subscriber(
                p("~goal_topic", "/ssw/goal"), ros.PoseStamped, self.on_goal, queue_size=1
            ),
        ]
        rospy.on_shutdown(self.stop)
        self.timer = rospy.Timer(rospy.Duration(1.0 / self.rate_hz), self.tick)

    def _stamp(self, header: Any) -> float:
        t = header.stamp.to_sec()
        return t if t > 0.0 else self.rospy.get_time()

    def on_scan(self, msg: Any) -> None:
        try:
            with self.lock:
                self.runner.on_scan(msg, self._stamp(msg.header))
        except ValueError as e:  # ScanError: a malformed scan is skipped, not fatal
            self.rospy.logwarn_throttle(5.0, f"ssw: scan ignored: {e}")

    def on_odom(self, msg: Any) -> None:
        pp, tw = msg.pose.pose, msg.twist.twist
        pose = (pp.position.x, pp.position.y, yaw_of(pp.orientation))
        with self.lock:
            self.odom_frame, self.base_frame = msg.header.frame_id, msg.child_frame_id
            self.pose = np.array(pose)
            self.runner.on_odom(pose, (tw.linear.x, tw.angular.z), self._stamp(msg.header))
            if self._pending_goal is not None:
                xy, frame = self._pending_goal
                self._pending_goal = None
                self._set_goal(xy, frame)

    def on_goal(self, msg: Any) -> None:
        xy = (msg.pose.position.x, msg.pose.position.y)
        with self.lock:
            self._set_goal(xy, msg.header.frame_id)

    def _set_goal(self, xy: tuple[float, float], frame: str) -> None:
        goal = goal_in_odom(xy, frame, self.odom_frame, self.base_frame, self.pose)
        if goal is None:
            if self.pose is None and frame:
                self._pending_goal = (xy, frame)  # resolved at the first odometry message
                return
            self.rospy.logwarn(
                f"ssw: goal in frame {frame!r} ignored: use the odometry frame "
                f"{self.odom_frame!r} or the robot frame {self.base_frame!r}"
            )
            return
        self.runner.set_goal(*goal)
        self.rospy.loginfo(f"ssw: goal ({goal[0]:.2f}, {goal[1]:.2f}) in the odometry frame")

    def tick(self, _event: Any = None) -> None:
        now = self.rospy.get_time()
        try:
            with self.lock:
                cmd = self.runner.step(now)
        except Exception as e:  # a failing policy must not leave the last command running
            self.rospy.logerr_throttle(5.0, f"ssw: policy step failed, stopping: {e}")
            cmd = np.zeros(2)
        self.publish(cmd)

    def publish(self, cmd: np.ndarray) -> None:
        msg = self.ros.Twist()
        msg.linear.x, msg.angular.z = float(cmd[0]), float(cmd[1])
        self.pub.publish(msg)

    def stop(self) -> None:
        """Stop the timer and send a zero command."""
        self.timer.shutdown()
        try:
            self.publish(np.zeros(2))
        except Exception:  # publishing during shutdown may fail; nothing more to do
            pass


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ssw-ros-node`` (ROS remappings and ``_param:=value`` accepted)."""
    try:
        ros = import_ros()
    except RosUnavailableError as e:
        print(f"ssw-ros-node: error: {e}", file=sys.stderr)
        return 1
    rospy = ros.rospy
    argv = list(sys.argv if argv is None else ["ssw-ros-node", *argv])
    rest = rospy.myargv(argv)[1:]
    if rest and rest[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    if rest:
        print(f"ssw-ros-node: error: unexpected arguments {rest}", file=sys.stderr)
        return 2
    rospy.init_node("ssw_policy", argv=argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        RosPolicyNode(ros)
    except (ValueError, OSError, KeyError, RuntimeError) as e:
        rospy.logfatal(f"ssw-ros-node: {e}")
        return 1
    rospy.spin()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
