"""The command line's requests to a node's agent: a bundle sent, the store listed, bad requests
answered with the reason and nothing changed."""

import base64
import json

import pytest

from fsw.dtn.agent import Agent
from fsw.dtn.bundle import BundleFlag, decode_bundle
from fsw.dtn.requests import answer
from fsw.dtn.store import BundleStore

T0 = 800_000_000_000


def agent(quota=1_000_000):
    return Agent("earth", BundleStore(":memory:", quota), lambda peer, frame: None, lambda bundle: None)


def ask(a, **request):
    return json.loads(answer(a, json.dumps(request).encode(), T0))


def test_send_stores_a_bundle_from_the_service_and_ls_lists_it():
    a = agent()
    sent = ask(a, op="send", to="dtn://cobot-3/mission", service="ops", payload=base64.b64encode(b"plan").decode(),
               lifetime_s=60, report=True)
    assert sent == {"ok": True, "id": f"dtn://earth/ops {T0} 0  ", "bytes": 4}
    (held,) = ask(a, op="ls")["bundles"]
    assert held["id"] == sent["id"] and held["destination"] == "dtn://cobot-3/mission"
    assert held["expires_ms"] == T0 + 60_000
    flags = decode_bundle(a.store.data(sent["id"])).primary.flags
    assert flags & BundleFlag.REPORT_DELIVERY and flags & BundleFlag.REPORT_DELETION


@pytest.mark.parametrize("request_, error", [
    (b"not json", "not a JSON request"),
    (b"[1]", '"op"'),
    (json.dumps({"op": "rm"}).encode(), '"op"'),
    (json.dumps({"op": "send"}).encode(), '"to"'),
    (json.dumps({"op": "send", "to": "dtn:none"}).encode(), "dtn:none"),
    (json.dumps({"op": "send", "to": "http://x"}).encode(), "http://x"),
    (json.dumps({"op": "send", "to": "dtn://cobot-1/x", "service": "a/b"}).encode(), '"service"'),
    (json.dumps({"op": "send", "to": "dtn://cobot-1/x", "lifetime_s": 0}).encode(), '"lifetime_s"'),
    (json.dumps({"op": "send", "to": "dtn://cobot-1/x", "lifetime_s": True}).encode(), '"lifetime_s"'),
    (json.dumps({"op": "send", "to": "dtn://cobot-1/x", "payload": "%%%"}).encode(), '"payload"'),
])
def test_a_bad_request_is_answered_with_why_and_changes_nothing(request_, error):
    a = agent()
    got = json.loads(answer(a, request_, T0))
    assert got["ok"] is False and error in got["error"]
    assert a.held() == [] and a.counters.created == 0


def test_a_full_store_refuses_the_bundle():
    a = agent(quota=100)
    got = ask(a, op="send", to="dtn://cobot-1/x", payload=base64.b64encode(bytes(500)).decode())
    assert got["ok"] is False and "full" in got["error"]
    assert a.held() == []


def test_any_endpoint_is_a_destination_a_daemon_beyond_earth_included():
    got = ask(agent(), op="send", to="dtn://ud3tn-gs/sink")
    assert got["ok"] is True
