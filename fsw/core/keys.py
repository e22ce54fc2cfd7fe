"""Zenoh key expressions of a swarm (DESIGN.md section 3), built in one place."""

from __future__ import annotations

DEFAULT_SWARM = "titan"


class Keys:
    """The key layout `ss/<swarm>/...` of one swarm."""

    def __init__(self, swarm: str = DEFAULT_SWARM):
        if not swarm or any(c in swarm for c in "/*$?#"):
            raise ValueError(f"invalid swarm name {swarm!r}: use letters, digits, '-' or '_'")
        self.swarm = swarm
        self.root = f"ss/{swarm}"

    def alive(self, node: str) -> str:
        return f"{self.root}/alive/{node}"

    def hosted(self, host: str, node: str) -> str:
        """Presence of a Cobot `node` on the host process `host`: the simulator's lockstep roster."""
        return f"{self.root}/hosted/{host}/{node}"

    def radio(self, process: str) -> str:
        """What the radio nodes of `process` (a host, the homebase) transmitted in one step."""
        return f"{self.root}/radio/{process}"

    def status(self, node: str) -> str:
        return f"{self.root}/status/{node}"

    def space(self, node: str) -> str:
        """What `node` (the homebase, Earth) put on the link to Earth, with when it left."""
        return f"{self.root}/space/{node}"

    def dtn(self, node: str) -> str:
        """Queryable: requests to `node`'s bundle agent (fsw/dtn/requests.py), from the command line."""
        return f"{self.root}/dtn/{node}"

    @property
    def clock(self) -> str:
        return f"{self.root}/sim/clock"

    @property
    def sim_links(self) -> str:
        """The radio propagation table the simulator publishes (SS_RADIO_LINK frames)."""
        return f"{self.root}/sim/links"

    @property
    def sim_lockstep(self) -> str:
        """Queryable: the port of the simulator's lockstep link (`hil/link.py`)."""
        return f"{self.root}/sim/lockstep"

    def sim_links_of(self, node: str) -> str:
        """One node's share of the propagation table: the entries that name it."""
        return f"{self.root}/sim/links/{node}"

    @property
    def sim_bays(self) -> str:
        """What the Home-base's bay chargers measure (SS_BAY_SENSE), from the simulator."""
        return f"{self.root}/sim/bays"

    @property
    def hb_chargers(self) -> str:
        """The power each bay's charger may take (SS_BAY_CHARGE), from the Home-base's power manager."""
        return f"{self.root}/hb/chargers"

    @property
    def ctl_faults(self) -> str:
        return f"{self.root}/ctl/faults"

    def node_of(self, key: str) -> str:
        """The last path element of a key: the node name of `alive/<node>` or `radio/<node>`."""
        return key.rsplit("/", 1)[-1]

    def host_of(self, key: str) -> str:
        """The host of a `hosted/<host>/<node>` key."""
        return key.split("/")[-2]


def cobot_node(sysid: int) -> str:
    return f"cobot-{sysid}"


def host_name(sysids) -> str:
    """The name of the host process of these Cobots: `host-<lowest system id>`, unique as long as
    no Cobot is hosted twice (which the swarm refuses anyway: one system id, one flight software)."""
    return f"host-{min(sysids)}"


HOMEBASE_NODE = "homebase"
EARTH_NODE = "earth"  # the Earth ground station: a DTN node, not on the radio or the MAVLink links
SIM_NODE = "sim"
MAX_COBOT_ID = 199  # Cobot system ids are 1..199 (the homebase and the sim take ids above)
HOMEBASE_SYSID = 200  # the Home-base's MAVLink system id, also its number as a radio node
BAY_PARTNER_BASE = 240  # a bay's steel plate reads as docking partner 240 + bay (1..MAX_BAYS) on SS_DOCK_SENSE
MAX_BAYS = 8
SIM_SYSID = 251  # source id of the sim bridge's HIL frames; never seen on a ground-control link


def is_cobot(sysid: int) -> bool:
    return 1 <= sysid <= MAX_COBOT_ID


def radio_node_name(node: int) -> str:
    """The node name of a radio node number (a MAVLink system id)."""
    return HOMEBASE_NODE if node == HOMEBASE_SYSID else cobot_node(node)


def sysid_of_cobot_node(node: str) -> int | None:
    """The system id in a `cobot-<sysid>` node name, or None for other nodes."""
    prefix = "cobot-"
    if node.startswith(prefix) and node[len(prefix):].isdigit():
        return int(node[len(prefix):])
    return None


def bay_partner(bay: int) -> int:
    """The partner id a Cobot's docking face reads on bay `bay`'s plate."""
    return BAY_PARTNER_BASE + bay


def bay_of_partner(partner: int) -> int | None:
    """The bay whose plate a docking face reads as `partner`, or None (a Cobot, or nothing)."""
    bay = partner - BAY_PARTNER_BASE
    return bay if 1 <= bay <= MAX_BAYS else None
