"""rctfc: quaternion robust trajectory tracking control (RCT) for quadrotors over MAVLink."""

__version__ = "0.1.0"
