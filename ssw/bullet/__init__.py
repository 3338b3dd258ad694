"""The PyBullet 3D validation world (the Gazebo stand-in) behind the ``ssw.types.Backend``.

``World`` runs a Jackal (``assets/jackal/jackal.urdf``, validated with yourdfpy and loaded with
PyBullet) with an emulated Hokuyo UTM-30LX (one ``rayTestBatch`` per 40 Hz frame), the Scene's
static obstacles merged into one trimesh mesh, and the Scene's pedestrians as kinematic bodies
driven by the same ORCA crowd as the 2D sim. ``ssw.bullet.maps`` holds the three Gazebo-style
maps. Importing this package imports pybullet; ``ssw.envs`` imports it only for
``backend="bullet"``.
"""

from ssw.bullet.config import BulletConfig
from ssw.bullet.drive import SkidSteerDrive, wheel_rates
from ssw.bullet.errors import BulletWorldError
from ssw.bullet.jackal import UrdfFacts, check_model, read_urdf
from ssw.bullet.world import World

__all__ = [
    "BulletConfig",
    "BulletWorldError",
    "SkidSteerDrive",
    "UrdfFacts",
    "World",
    "check_model",
    "read_urdf",
    "wheel_rates",
]
