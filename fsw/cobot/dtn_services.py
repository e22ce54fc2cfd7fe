"""A Cobot's own DTN endpoints, what its bundle agent delivers to it:

- dtn://cobot-K/mission takes a QGroundControl plan file (fsw/cobot/mission_plan.py), checks it
  as a MAVLink upload is checked, and loads it into the mission store as an upload would (its
  listeners reload the navigator; the lists persist); refused while a MAVLink transfer is under
  way, as PX4 refuses a second upload. The answer goes back to the bundle's source as a bundle:
  a JSON object with the MAV_MISSION_RESULT's name and, when refused, which list and item and
  why. The ground station hears a STATUSTEXT either way.

A bundle for another service is logged and counted: delivered (the agent's job ends there),
nothing serves it.
"""

from __future__ import annotations

import json
import logging
from typing import Callable

from fsw.core.mavlink import mav
from fsw.cobot.mavlink_endpoint import MavlinkEndpoint
from fsw.cobot.mission import MissionStore
from fsw.cobot.mission_plan import LIST_NAMES, PlanError, load_plan, result_name
from fsw.cobot.mission_protocol import State
from fsw.dtn.agent import Agent
from fsw.dtn.bundle import Bundle
from fsw.dtn.store import QuotaFull

log = logging.getLogger("dtn")

ANSWER_LIFETIME_MS = 7 * 24 * 3600 * 1000  # it crosses the light time twice and may wait for passes


class CobotServices:
    def __init__(self, endpoint: MavlinkEndpoint, clock_ms: Callable[[], int]):
        self.endpoint = endpoint
        self.clock_ms = clock_ms
        self.agent: Agent | None = None  # set once the node's agent exists (it delivers here)
        self.unserved = 0

    def deliver(self, bundle: Bundle) -> None:
        service = bundle.primary.destination.service
        if service == "mission":
            self._answer(bundle, self._mission(bundle.payload))
        else:
            self.unserved += 1
            log.info("bundle for %s from %s: no such service here", bundle.primary.destination, bundle.primary.source)

    def _mission(self, plan: bytes) -> dict:
        store: MissionStore = self.endpoint.missions
        try:
            if self.endpoint.mission.state is not State.IDLE:
                raise PlanError("a MAVLink mission transfer is under way", mav.MAV_MISSION_DENIED)
            lists = load_plan(plan)
        except PlanError as exc:
            self.endpoint.statustext(mav.MAV_SEVERITY_WARNING, f"DTN mission refused: {exc}"[:150])
            return {"result": result_name(exc.result), "list": LIST_NAMES[exc.mission_type],
                    "item": exc.item, "reason": str(exc)}
        for mission_type, items in lists.items():
            if items:
                store.replace(mission_type, items)
            else:
                store.clear(mission_type)
        counts = {LIST_NAMES[t]: len(items) for t, items in lists.items()}
        self.endpoint.statustext(mav.MAV_SEVERITY_INFO, "DTN mission loaded: " + ", ".join(f"{n} {k}" for k, n in counts.items()))
        return {"result": "MAV_MISSION_ACCEPTED", **counts}

    def _answer(self, request: Bundle, body: dict) -> None:
        if self.agent is None or request.primary.source.is_null:
            return
        try:
            self.agent.submit(request.primary.destination.service, request.primary.source, json.dumps(body).encode(),
                              self.clock_ms(), ANSWER_LIFETIME_MS)
        except QuotaFull:
            log.warning("no room for the answer to %s's bundle", request.primary.source)
