"""``ssmr discovery-server [--address A] [--port P]``: the Fast DDS discovery server.

Runs the ``fast-discovery-server`` of the Fast DDS wheel (else the one on ``PATH``) in the
foreground, with ``LD_LIBRARY_PATH`` pointing at the wheels' libraries
(:mod:`ssmr_control.orchestration.discovery`), on 127.0.0.1:11811 by default, until Ctrl-C.
Nodes use it with ``ROS_DISCOVERY_SERVER=ADDRESS:PORT`` (``docs/fleet.md``).
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import sys

__all__ = ["register"]


def discovery_server(args: argparse.Namespace) -> int:
    """Replace this process by the server (signals then reach it directly)."""
    from ssmr_control.cli.main import CliError
    from ssmr_control.orchestration.discovery import server_argv, server_env

    try:
        ipaddress.ip_address(args.address)
    except ValueError:
        raise CliError(f"--address {args.address!r}: not an IPv4 or IPv6 address") from None
    if not 0 < args.port < 65536:
        raise CliError(f"--port must be in 1..65535, got {args.port}")
    try:
        argv = server_argv(args.address, args.port)
    except FileNotFoundError as exc:
        raise CliError(str(exc)) from None
    print(f"discovery server on {args.address}:{args.port}; in each node's environment: "
          f"export ROS_DISCOVERY_SERVER={args.address}:{args.port}", file=sys.stderr, flush=True)
    os.execve(argv[0], argv, server_env())
    return 0   # pragma: no cover - execve does not return


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``discovery-server``."""
    p = sub.add_parser("discovery-server", help="run the Fast DDS discovery server (for fleets)",
                       description=__doc__.splitlines()[0])
    p.add_argument("--address", default="127.0.0.1",
                   help="UDP address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=11811, help="UDP port (default 11811)")
    p.set_defaults(func=discovery_server)
