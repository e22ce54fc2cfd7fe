"""The Titan world: pybullet rigid bodies, rotors, drag, terrain, sensors and batteries."""
