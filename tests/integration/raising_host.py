"""`python -m tests.integration.raising_host --sysid 6-7 --raise-sysid 7 --at 3`: a Cobot host whose
one Cobot's flight software raises once simulation time passes `--at` seconds after its first
step: the fault that `test_hosts.py` needs to see a host stop that Cobot alone."""

from __future__ import annotations

import argparse
import sys

from fsw.cobot.host import CobotHost, run_host
from fsw.cobot.node import CobotNode
from fsw.core.cli_args import add_common, keys_from, sysid, sysid_list
from fsw.core.keys import cobot_node, host_name
from fsw.core.runtime import run_stepping_node, setup_logging


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.integration.raising_host")
    parser.add_argument("--sysid", type=sysid_list, required=True)
    parser.add_argument("--raise-sysid", type=sysid, required=True)
    parser.add_argument("--at", type=float, required=True, help="simulation seconds after its first step")
    add_common(parser)
    args = parser.parse_args(argv)
    keys = keys_from(parser, args)
    setup_logging(host_name(args.sysid), args.run_dir, nodes=[cobot_node(k) for k in args.sysid])

    class RaisingCobot(CobotNode):
        first_usec: int | None = None

        def step(self, datagram: bytes) -> bytes | None:
            frame = super().step(datagram)
            if self.sysid == args.raise_sysid:
                self.first_usec = self._time_usec if self.first_usec is None else self.first_usec
                if self._time_usec - self.first_usec >= args.at * 1e6:
                    raise RuntimeError("injected flight-software fault")
            return frame

    return run_stepping_node(
        lambda transport, stop: run_host(CobotHost(args.sysid, args.run_dir, RaisingCobot), transport, keys, stop), args.router)


if __name__ == "__main__":
    sys.exit(main())
