"""Geometry: shape tests (``shapes``) and exact ray casting (``raycast``)."""
