"""DDS discovery: the Fast DDS discovery server, and why a node may not be discovered.

Every ``ssmr`` process is one DDS participant. Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST`` a participant finds only about :data:`PARTICIPANT_LIMIT` others on its domain
(the localhost peer list covers that many participant ids); beyond that, or across hosts,
the ROS 2 answer is the discovery server: one ``fast-discovery-server`` process, and
``ROS_DISCOVERY_SERVER=HOST:PORT`` in every node's environment (``docs/fleet.md``).

The server ships in the Fast DDS wheel (``.venv/bin/fast-discovery-server``) but does not
find its libraries by itself: :func:`server_env` points ``LD_LIBRARY_PATH`` at the shared
libraries of the ``ros-fastrtps`` and ``ros-fastcdr`` wheels.
"""

from __future__ import annotations

import importlib.metadata
import os
from pathlib import Path
import shutil
from typing import Any, Mapping

from ssmr_control.orchestration.procs import Child, start_child

__all__ = ["PARTICIPANT_LIMIT", "DEFAULT_PORT", "server_binary", "server_env", "server_argv",
           "start_server", "likely_causes"]

#: Other participants a participant finds under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
PARTICIPANT_LIMIT = 32
#: The discovery server's default UDP port.
DEFAULT_PORT = 11811
_WHEELS = ("ros-fastrtps", "ros-fastcdr")


def _wheel_files(dist: str) -> list[Path]:
    try:
        d = importlib.metadata.distribution(dist)
    except importlib.metadata.PackageNotFoundError:
        return []
    return [Path(str(d.locate_file(f))).resolve() for f in d.files or ()]


def server_binary() -> Path:
    """The wheel's ``fast-discovery-server``, else the one on ``PATH``; FileNotFoundError
    saying where it was looked for.
    """
    for f in _wheel_files("ros-fastrtps"):
        if f.name == "fast-discovery-server" and f.is_file():
            return f
    found = shutil.which("fast-discovery-server")
    if found is None:
        raise FileNotFoundError("fast-discovery-server: not in the ros-fastrtps wheel and not on "
                                "PATH (install the requirements, or source a ROS 2 installation)")
    return Path(found)


def server_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """``base`` (default: this environment) with the wheels' library folders first in
    ``LD_LIBRARY_PATH`` (what ``ldd .venv/bin/fast-discovery-server`` finds missing:
    libfastrtps, libfastcdr, and the bundled tinyxml2/ssl/crypto).
    """
    env = dict(os.environ if base is None else base)
    dirs: list[str] = []
    for dist in _WHEELS:
        for f in _wheel_files(dist):
            if ".so" in f.name and "cpython" not in f.name and str(f.parent) not in dirs:
                dirs.append(str(f.parent))
    old = env.get("LD_LIBRARY_PATH", "")
    env["LD_LIBRARY_PATH"] = os.pathsep.join(dirs + ([old] if old else []))
    return env


def server_argv(address: str = "127.0.0.1", port: int = DEFAULT_PORT,
                server_id: int = 0) -> list[str]:
    """The server's command line: listen on UDP ``address:port`` as server ``server_id``."""
    return [str(server_binary()), "-i", str(server_id), "-l", address, "-p", str(port)]


def start_server(log: Path, address: str = "127.0.0.1", port: int = DEFAULT_PORT) -> Child:
    """The discovery server as a child (parent-death signal, output in ``log``)."""
    return start_child("fast-discovery-server", server_argv(address, port), log, env=server_env())


def likely_causes(node: Any = None) -> str:
    """Why a node may not have been discovered, most likely first, from the environment
    (and, given ``node``, how many nodes it sees).
    """
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    server = os.environ.get("ROS_DISCOVERY_SERVER", "")
    rng = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    seen = ""
    n = -1
    if node is not None and not server:     # a discovery-server client sees only its matches
        try:
            n = len(node.get_node_names())
            seen = f"; this process sees {n} node(s) on domain {domain}"
        except Exception:   # a context already shut down: no count
            pass
    limit = (f"the participant limit: under ROS_AUTOMATIC_DISCOVERY_RANGE={rng} a participant "
             f"finds only about {PARTICIPANT_LIMIT} others (each ssmr process is one){seen}; with "
             "more, use a discovery server (ssmr discovery-server, docs/fleet.md)")
    ds = (f"the discovery server: ROS_DISCOVERY_SERVER={server} is set; is a server running there "
          "(ssmr discovery-server) and do all nodes use the same one?")
    mismatch = (f"a domain mismatch: this process uses ROS_DOMAIN_ID={domain}; the nodes must use "
                "the same domain (and discovery range)")
    if server:
        causes = [ds, mismatch]
    else:
        causes = [limit, mismatch] if n >= PARTICIPANT_LIMIT - 4 else [mismatch, limit]
    return "likely cause: " + "; or ".join(causes)
