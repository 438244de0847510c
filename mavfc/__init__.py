"""mavfc: a modular, MAVLink-native quadcopter autopilot (see docs/ARCHITECTURE.md)."""

__version__ = "0.1.0"
