"""Controllers for elastic-joint and antagonistic robots, imported as ``elastic_pin.control``.

Each controller is a callable ``controller(t, measurement) -> u`` that reads only what the
robot's sensors give (a :class:`elastic_pin.Measurement`) and returns motor torques.
"""

__all__: list[str] = []
