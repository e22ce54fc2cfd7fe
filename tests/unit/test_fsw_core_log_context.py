"""A process running several nodes: each record says whose code logged it, and each node's file
holds its own records only."""

import logging

from fsw.core.log_context import logging_as
from fsw.core.runtime import setup_logging


def test_records_go_to_the_node_whose_code_runs(tmp_path):
    setup_logging("host-1-2", tmp_path, nodes=["cobot-1", "cobot-2"])
    log = logging.getLogger("test")
    try:
        with logging_as("cobot-1"):
            log.info("one speaks")
            with logging_as("cobot-2"):
                log.info("two speaks")
            log.info("one again")
        log.info("the host speaks")
    finally:
        for handler in logging.getLogger().handlers:
            handler.flush()
        logging.basicConfig(force=True, handlers=[logging.NullHandler()])
    logs = tmp_path / "logs"
    one, two, host = ((logs / f"{name}.log").read_text() for name in ("cobot-1", "cobot-2", "host-1-2"))
    assert "one speaks" in one and "one again" in one and "two speaks" not in one and "host speaks" not in one
    assert "two speaks" in two and "one" not in two
    assert all(text in host for text in ("one speaks", "two speaks", "one again", "the host speaks"))
    assert " cobot-2 test INFO two speaks" in host and " - test INFO the host speaks" in host
