"""Where a process's direct connections go, from the router's endpoint (no Zenoh session needed)."""

import pytest

from fsw.core.transport import endpoint_host, listen_host


@pytest.mark.parametrize("endpoint, host", [
    ("tcp/127.0.0.1:7447", "127.0.0.1"), ("tcp/10.0.0.1:7447", "10.0.0.1"), ("tcp/[::1]:7447", "::1"),
    ("tcp/localhost:7447", "localhost"), ("tcp/titan-gw.example:7447", "titan-gw.example"),
])
def test_the_machine_of_an_endpoint(endpoint, host):
    assert endpoint_host(endpoint) == host


@pytest.mark.parametrize("endpoint, listen", [
    ("tcp/127.0.0.1:7447", "127.0.0.1"), ("tcp/127.0.0.2:7447", "127.0.0.2"), ("tcp/[::1]:7447", "::1"),
    ("tcp/localhost:7447", "localhost"), ("tcp/10.0.0.1:7447", "0.0.0.0"), ("tcp/0.0.0.0:7447", "0.0.0.0"),
])
def test_direct_connections_stay_on_loopback_when_the_router_does(endpoint, listen):
    assert listen_host(endpoint) == listen
