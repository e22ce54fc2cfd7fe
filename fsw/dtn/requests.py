"""What a node's bundle agent answers on the command line's behalf (`shapeshifter dtn send` and
`dtn ls`): a request and its answer are JSON objects, so the ground program needs no bundle code.

- {"op": "send", "to": EID, "service": S, "payload": base64, "lifetime_s": N, "report": bool}:
  a bundle from dtn://<node>/<S>, stored to go; answered with its id;
- {"op": "ls"}: the bundles the node holds, oldest first.

Every answer is {"ok": true, ...} or {"ok": false, "error": why}: a bad request changes nothing.
"""

from __future__ import annotations

import base64
import binascii
import json

from fsw.core.transport import Requests
from fsw.dtn.agent import Agent
from fsw.dtn.bundle import EID, BundleError, BundleFlag
from fsw.dtn.store import QuotaFull, bundle_key

MAX_LIFETIME_S = 365 * 24 * 3600
REPORTS = BundleFlag.REPORT_DELIVERY | BundleFlag.REPORT_DELETION


class RequestError(ValueError):
    """A request that cannot be served; the message says why."""


def serve(requests: Requests | None, agent: Agent, now_ms: int) -> None:
    """Answer the requests that came since the last call (None: a node that serves none)."""
    if requests is not None:
        for request in requests.drain():
            request.answer(answer(agent, request.payload, now_ms))


def answer(agent: Agent, request: bytes, now_ms: int) -> bytes:
    try:
        body = _serve(agent, _parse(request), now_ms)
        return json.dumps({"ok": True, **body}).encode()
    except RequestError as exc:
        return json.dumps({"ok": False, "error": str(exc)}).encode()


def _parse(request: bytes) -> dict:
    try:
        value = json.loads(request)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RequestError(f"not a JSON request: {exc}") from None
    if not isinstance(value, dict) or value.get("op") not in ("send", "ls"):
        raise RequestError('a request is an object with "op" "send" or "ls"')
    return value


def _serve(agent: Agent, request: dict, now_ms: int) -> dict:
    if request["op"] == "ls":
        return {"bundles": [{"id": h.key, "destination": h.destination, "bytes": h.size, "received_ms": h.received_ms,
                             "expires_ms": h.expires_ms, "copies": h.copies} for h in agent.held()]}
    to, service, lifetime = request.get("to"), request.get("service", "cli"), request.get("lifetime_s", 3600)
    if not isinstance(to, str):
        raise RequestError('"to": the destination EID, dtn://node/service')
    if not isinstance(service, str) or not service or "/" in service:
        raise RequestError(f'"service" {service!r}: a name without "/"')
    if isinstance(lifetime, bool) or not isinstance(lifetime, (int, float)) or not 0 < lifetime <= MAX_LIFETIME_S:
        raise RequestError(f'"lifetime_s" {lifetime!r}: seconds, within 0..{MAX_LIFETIME_S}')
    try:
        payload = base64.b64decode(request.get("payload", ""), validate=True)
    except (binascii.Error, TypeError, ValueError):
        raise RequestError('"payload": base64') from None
    try:
        destination = EID(to)
        if destination.is_null:
            raise BundleError("the null endpoint is no destination")
        bundle = agent.submit(service, destination, payload, now_ms, round(lifetime * 1000),
                              flags=REPORTS if request.get("report") else 0)
    except BundleError as exc:
        raise RequestError(f"{to}: {exc}") from None
    except QuotaFull as exc:
        raise RequestError(f"refused, the store is full: {exc}") from None
    return {"id": bundle_key(bundle.id), "bytes": len(payload)}
