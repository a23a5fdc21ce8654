"""URDF models shipped with dynid (see the top-level ``models/`` folder)."""
