"""Disruption-tolerant networking (BPv7 store-and-forward, RFC 9171): the bundle layer
(`cbor`, `bundle`) and each node's persistent store (`store`); the agents, routing and
convergence layers are built next (the DTN issue)."""
