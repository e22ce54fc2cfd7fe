"""Disruption-tolerant networking (BPv7 store-and-forward): built by the DTN issue; empty until then."""
