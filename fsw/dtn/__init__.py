"""Disruption-tolerant networking (BPv7 store-and-forward, RFC 9171): the bundle layer
(`cbor`, `bundle`), each node's persistent store (`store`), the agent's logic with its routing
(`agent`, `routing`), MTCP, µD3TN's TCP convergence layer (`mtcp`), and the Earth link's
contact plan (`contact_plan`); hosting the agents, the radio convergence layer and the Earth
node are built next (the DTN issue)."""
