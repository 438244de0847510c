"""``mavfc-sim``: the simulator as a PX4 simulator-API server (HIL, and any PX4-protocol autopilot)."""
