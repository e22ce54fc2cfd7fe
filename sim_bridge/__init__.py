"""The Titan world: pybullet rigid bodies, rotors, drag, terrain, sensors and batteries."""

from fsw.core.native import ensure_fresh

ensure_fresh()  # before any compiled module can be imported
