"""Test driver for tests/deploy/test_ros_node.py (run as a script, not collected by pytest).

Publishes a 720-beam 270 deg scan of free space (inf, a few NaN) at 40 Hz and odometry at the
origin at 40 Hz, records the node's /cmd_vel, and prints one JSON object:
{"phases": {name: [[t_since_phase_start_s, v, omega], ...]}, "startup_s": float}.

Phases: "param" (goal from the node's ~goal parameter, straight ahead), "left" (a goal
PoseStamped 3 m to the left in the robot frame), "stale" (scans stop, odometry goes on).
"""

from __future__ import annotations

import json
import math
import sys
import time

from ssw.deploy.ros_node import import_ros

PHASE_S = 1.2
STARTUP_TIMEOUT_S = 40.0


def main() -> int:
    ros = import_ros()
    rospy = ros.rospy
    rospy.init_node("ssw_test_driver", disable_signals=True)
    scan_pub = rospy.Publisher("/front/scan", ros.LaserScan, queue_size=2)
    odom_pub = rospy.Publisher("/odometry/filtered", ros.Odometry, queue_size=2)
    goal_pub = rospy.Publisher("/ssw/goal", ros.PoseStamped, queue_size=1, latch=True)
    phase = ["startup"]
    t0 = [time.monotonic()]
    log: dict[str, list[list[float]]] = {"startup": [], "param": [], "left": [], "stale": []}

    def on_cmd(msg):
        log[phase[0]].append([time.monotonic() - t0[0], msg.linear.x, msg.angular.z])

    rospy.Subscriber("/cmd_vel", ros.Twist, on_cmd, queue_size=50)

    n = 720
    scan = ros.LaserScan()
    scan.header.frame_id = "front_laser"
    scan.angle_min, scan.angle_max = -0.75 * math.pi, 0.75 * math.pi
    scan.angle_increment = 1.5 * math.pi / (n - 1)
    scan.range_min, scan.range_max = 0.05, 30.0
    scan.ranges = [math.nan if i % 97 == 0 else math.inf for i in range(n)]
    odom = ros.Odometry()
    odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
    odom.pose.pose.orientation.w = 1.0

    def publish(send_scan: bool) -> None:
        now = rospy.Time.now()
        if send_scan:
            scan.header.stamp = now
            scan_pub.publish(scan)
        odom.header.stamp = now
        odom_pub.publish(odom)

    def run_for(seconds: float, send_scan: bool = True, until=None) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            publish(send_scan)
            if until is not None and until():
                return True
            time.sleep(0.025)
        return False

    start = time.monotonic()
    moving = run_for(STARTUP_TIMEOUT_S, until=lambda: any(c[1] > 0 for c in log["startup"]))
    startup_s = time.monotonic() - start
    if not moving:
        print(json.dumps({"error": "the node never moved", "phases": log}))
        return 1
    for name in ("param", "left", "stale"):
        if name == "left":
            goal = ros.PoseStamped()
            goal.header.frame_id = "base_link"
            goal.header.stamp = rospy.Time.now()
            goal.pose.position.y = 3.0
            goal.pose.orientation.w = 1.0
            goal_pub.publish(goal)
        phase[0], t0[0] = name, time.monotonic()
        run_for(PHASE_S, send_scan=(name != "stale"))
    print(json.dumps({"phases": log, "startup_s": startup_s}))
    rospy.signal_shutdown("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
