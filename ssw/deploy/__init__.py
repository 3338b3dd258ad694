"""The sim-to-real path: a trained policy on a real robot's scan and odometry.

- ``ScanAdapter`` / ``ScanMsg`` / ``BeamLayout`` (ssw.deploy.scan_adapter): any planar scanner's
  ``sensor_msgs/LaserScan`` resampled to the policy's beam layout (REP-117 special values);
- ``PolicyRunner`` / ``RunnerConfig`` (ssw.deploy.runner): stamped scans + odometry + a goal ->
  (v, omega) at 20 Hz, with the 40-frame calibrated history and the staleness stop;
- ssw.deploy.export: TorchScript / ONNX export of the DDPG actor and ``ExportedPolicy``
  (imports torch; not imported here);
- ssw.deploy.ros_node: the ROS 1 node ``ssw-ros-node`` (imports rospy; not imported here).
"""

from ssw.deploy.runner import PolicyRunner, RunnerConfig
from ssw.deploy.scan_adapter import BeamLayout, ScanAdapter, ScanError, ScanMsg

__all__ = ["BeamLayout", "PolicyRunner", "RunnerConfig", "ScanAdapter", "ScanError", "ScanMsg"]
