"""Bundled robot descriptions: URDF files and their elastic-parameter sidecars (JSON).

Installed as ``elastic_pin.urdf``; :func:`elastic_pin.load_robot` reads them.
"""
