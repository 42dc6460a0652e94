"""docs/security.md against the facts: the Fast DDS in the virtual environment has no security
plugins (and says so when asked for security), and the SROS2 policy lets only the controller
publish cmd_vel and only the operator send way-points."""

from __future__ import annotations

from importlib import metadata
import os
from pathlib import Path
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

from conftest import REPO
import pytest

DOC = REPO / "docs" / "security.md"
POLICY = REPO / "docs" / "sros2_policy.xml"
SECURITY_SYMBOLS = ("PKIDH", "AESGCM", "Permissions", "AccessControl", "SecurityManager")


def _libfastrtps() -> Path:
    libs = sorted(Path(sys.prefix, "lib").glob("libfastrtps.so.*.*.*"))
    if not libs:
        pytest.skip("no libfastrtps in this environment's lib/ (not the PyPI wheels)")
    return libs[0]


def test_the_documented_version_is_the_installed_one():
    version = metadata.version("ros-fastrtps")
    lib = _libfastrtps()
    assert lib.name == f"libfastrtps.so.{version}"
    text = DOC.read_text()
    assert f"**{version}**" in text and f"libfastrtps.so.{version}" in text


def test_the_library_has_no_security_plugins():
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm (binutils) is not installed")
    out = subprocess.run([nm, "-DC", "--defined-only", str(_libfastrtps())], capture_output=True,
                         text=True, check=True).stdout
    assert out.count("RTPSParticipantImpl") > 10          # the symbols are there to be searched
    found = {s: out.count(s) for s in SECURITY_SYMBOLS}
    assert all(n == 0 for n in found.values()), found


_NODE = """
import rclpy
from rclpy.node import Node
rclpy.init()
try:
    Node("secure_probe")
    print("CREATED")
except Exception as exc:
    print("ERROR", exc)
"""


@pytest.mark.dds
def test_asking_for_security_fails_at_node_creation(tmp_path):
    enclave = tmp_path / "keystore" / "enclaves" / "probe"
    enclave.mkdir(parents=True)
    for f in ("identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem",
              "governance.p7s", "permissions.p7s"):
        (enclave / f).write_text("not a real certificate\n")
    env = dict(os.environ, ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY="Enforce",
               ROS_SECURITY_KEYSTORE=str(tmp_path / "keystore"))
    out = subprocess.run([sys.executable, "-c", _NODE, "--ros-args", "--enclave", "/probe"],
                         env=env, capture_output=True, text=True, timeout=60)
    assert "CREATED" not in out.stdout
    assert "doesn't have the security libraries" in out.stdout + out.stderr, out


def _rules() -> dict[str, list[tuple[str, str, str]]]:
    """Per enclave: (kind, permission, name) with names resolved in the profile's node."""
    root = ET.parse(POLICY).getroot()
    assert root.tag == "policy" and root.get("version")
    out: dict[str, list[tuple[str, str, str]]] = {}
    for ctx in root.findall("./contexts/context"):
        rules = out.setdefault(ctx.get("path", ""), [])
        for prof in ctx.findall("./profiles/profile"):
            ns, node = prof.get("ns"), prof.get("node")
            assert ns and node, ET.tostring(prof)
            base = ns.rstrip("/")
            for group in prof:
                kind = {"topics": "topic", "services": "service"}[group.tag]
                perms = [k for k in ("publish", "subscribe", "reply", "request") if group.get(k)]
                assert perms and all(group.get(p) in ("ALLOW", "DENY") for p in perms)
                for item in group:
                    assert item.tag == kind and item.text
                    name = item.text.strip()
                    if name.startswith("~"):
                        name = f"{base}/{node}/{name[1:]}"
                    elif not name.startswith("/"):
                        name = f"{base}/{name}"
                    rules += [(kind, p, name) for p in perms if group.get(p) == "ALLOW"]
    return out


def _who(rules, kind: str, perm: str, name: str) -> set[str]:
    return {e for e, rs in rules.items() if (kind, perm, name) in rs}


def test_only_the_controller_publishes_cmd_vel_and_only_the_operator_sends_waypoints():
    rules = _rules()
    assert set(rules) == {"/ssmr/controller", "/ssmr/robot", "/ssmr/operator"}
    assert _who(rules, "topic", "publish", "/cmd_vel") == {"/ssmr/controller"}
    assert _who(rules, "topic", "subscribe", "/cmd_vel") == {"/ssmr/robot"}
    assert _who(rules, "topic", "publish", "/controller/waypoints") == {"/ssmr/operator"}
    assert _who(rules, "topic", "subscribe", "/controller/waypoints") == {"/ssmr/controller"}
    for srv in ("start", "stop", "pause", "resume", "set_parameters"):
        assert _who(rules, "service", "request", f"/controller/{srv}") == {"/ssmr/operator"}
        assert _who(rules, "service", "reply", f"/controller/{srv}") == {"/ssmr/controller"}
    assert _who(rules, "topic", "publish", "/odom") == {"/ssmr/robot"}
    assert not any(name.endswith("*") for rs in rules.values() for _, _, name in rs)


def test_the_doc_names_the_policy_and_every_enclave():
    text = DOC.read_text()
    assert "(sros2_policy.xml)" in text
    for e in _rules():
        assert f"`{e}`" in text, e
    for var in ("ROS_SECURITY_ENABLE", "ROS_SECURITY_STRATEGY", "ROS_SECURITY_KEYSTORE"):
        assert var in text
