"""Disruption-tolerant networking (BPv7 store-and-forward, RFC 9171): the bundle layer
(`cbor`, `bundle`), each node's persistent store (`store`), and the agent's logic with its
routing (`agent`, `routing`); hosting the agents, the radio convergence layer and the Earth node
are built next (the DTN issue)."""
