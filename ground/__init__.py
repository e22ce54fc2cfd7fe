"""Ground-side programs: what a user runs against the swarm from outside it (the demo ground
station, the telemetry plots, the fault command and its scenarios) or beside it (the energy
analysis). They use `fsw.core` (keys, MAVLink, transport, clock), and the energy analysis the
simulator's pure rotor, drag and battery models; nothing of the flight software, the simulator or
the HIL contract imports them (the import contracts in pyproject.toml check both)."""
