"""Ground-side tools. They talk MAVLink only (pymavlink / MAVSDK), never mavfc internals, so each
one doubles as a test of the real protocol."""
