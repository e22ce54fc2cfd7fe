"""The PX4-like flight software of one Cobot."""
