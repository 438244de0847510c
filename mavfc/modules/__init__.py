"""Modules: one file each, a thin shell between the bus and a pure lib object (see base.py)."""
