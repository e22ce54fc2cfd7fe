"""Disruption-tolerant networking (BPv7 store-and-forward, RFC 9171): the bundle layer
(`cbor`, `bundle`), each node's persistent store (`store`), the agent's logic with its routing
(`agent`, `routing`), the convergence layers (`radio_cl` between swarm nodes, `mtcp` µD3TN's
TCP one) and the Earth link's contact plan (`contact_plan`); running the agents in the swarm's
processes and the Earth node are built next (the DTN issue)."""
