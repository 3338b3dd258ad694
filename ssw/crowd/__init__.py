"""ORCA pedestrians with the reference library's (RVO2) semantics, compiled with numba.

``Crowd(scene, params)`` steps a Scene's pedestrians; ``OrcaParams`` holds RVO2's parameters.
See ``ssw.crowd.crowd`` for the behaviour and ``ssw.crowd.orca_kernels`` for the port.
"""

from ssw.crowd.crowd import Crowd, OrcaParams

__all__ = ["Crowd", "OrcaParams"]
