"""The Home-base lander: its own MAVLink system and the gateway to ground control."""
