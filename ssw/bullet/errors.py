"""The error the PyBullet world raises for bad input (a malformed URDF, Scene or option)."""

from __future__ import annotations


class BulletWorldError(ValueError):
    """Bad input to ssw.bullet; the message is one line: ``<source>: <problem>``."""
