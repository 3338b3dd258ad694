"""The light 2D simulator: unicycle robot, ORCA crowd, exact 2D laser, exact collisions.

``World`` implements ``ssw.types.Backend``; ``LaserConfig`` is the Hokuyo UTM-30LX model.
"""

from ssw.sim2d.laser import Laser, LaserConfig, apply_noise
from ssw.sim2d.world import World

__all__ = ["Laser", "LaserConfig", "World", "apply_noise"]
