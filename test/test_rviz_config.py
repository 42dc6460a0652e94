"""``rviz/ssmr_control.rviz``: the fixed frame, the goal tool and every display's topic, against
the topics the nodes publish (read from their source), and that setup.py installs it."""

from __future__ import annotations

import ast
from pathlib import Path

from conftest import REPO
import yaml

RVIZ = REPO / "rviz" / "ssmr_control.rviz"
NODE_SOURCES = {"controller": REPO / "ssmr_control" / "ros" / "controller.py",
                "fake_robot": REPO / "ssmr_control" / "ros" / "fake_robot.py"}


def _resolve(name: str, node: str) -> str:
    """A topic name as a node called ``node`` in the root namespace resolves it."""
    if name.startswith("~/"):
        return f"/{node}/{name[2:]}"
    return name if name.startswith("/") else "/" + name


def published_topics() -> set[str]:
    """Every literal topic name passed to ``create_publisher`` in the nodes' source."""
    out = set()
    for node, path in NODE_SOURCES.items():
        for call in ast.walk(ast.parse(path.read_text())):
            if (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute)
                    and call.func.attr == "create_publisher" and len(call.args) >= 2
                    and isinstance(call.args[1], ast.Constant)):
                out.add(_resolve(call.args[1].value, node))
    return out


def _config() -> dict:
    return yaml.safe_load(RVIZ.read_text())


def _displays(displays: list) -> list[dict]:
    out = []
    for d in displays:
        out.append(d)
        out.extend(_displays(d.get("Displays", [])))     # display groups
    return out


def test_the_published_topics_are_read_from_the_source():
    topics = published_topics()
    assert {"/controller/path", "/controller/markers", "/odom", "/cmd_vel"} <= topics


def test_fixed_frame_is_odom_and_the_goal_tool_sends_goal_pose():
    vm = _config()["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "odom"
    goals = [t for t in vm["Tools"] if t["Class"] == "rviz_default_plugins/SetGoal"]
    assert len(goals) == 1 and goals[0]["Topic"]["Value"] == "/goal_pose"


def test_every_display_topic_is_published_by_a_node():
    topics = published_topics()
    shown = {}
    for d in _displays(_config()["Visualization Manager"]["Displays"]):
        if "Topic" in d:
            shown[d["Name"]] = d["Topic"]["Value"]
    assert shown, "no display with a topic"
    for name, topic in shown.items():
        assert topic in topics, (name, topic)
    # the controller's path and markers and the odometry are all shown
    assert {"/controller/path", "/controller/markers", "/odom"} <= set(shown.values())


def test_latched_markers_are_subscribed_transient_local():
    for d in _displays(_config()["Visualization Manager"]["Displays"]):
        if d.get("Topic", {}).get("Value") == "/controller/markers":
            assert d["Topic"]["Durability Policy"] == "Transient Local"


def test_setup_py_installs_the_rviz_file():
    tree = ast.parse((REPO / "setup.py").read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, "id", "") == "setup")
    data_files = next(k.value for k in call.keywords if k.arg == "data_files")
    for entry in data_files.elts:
        dest, files = entry.elts
        dest_src = ast.unparse(dest)
        if "rviz" in dest_src:
            assert ast.unparse(files) == "glob('rviz/*.rviz')"
            assert dest_src.replace(" ", "").endswith("+'/rviz'")
            break
    else:
        raise AssertionError("setup.py data_files has no rviz entry")
    assert RVIZ in {Path(p) for p in (REPO / "rviz").glob("*.rviz")}
