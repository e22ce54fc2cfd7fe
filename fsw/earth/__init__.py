"""The Earth ground station: a DTN node across the light time from the Home-base."""
