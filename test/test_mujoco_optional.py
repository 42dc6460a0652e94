"""MuJoCo is optional: without it everything but the physics plant works, and the physics
plant says in one line how to install it (no DDS; the installed nodes without MuJoCo:
test_install.py).

``sys.modules["mujoco"] = None`` makes ``import mujoco`` raise ImportError, as on a machine
without it.
"""

from __future__ import annotations

import sys

import pytest

from ssmr_control.cli.main import main
from ssmr_control.control.config import ConfigError
from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS, fake_robot_config
from ssmr_control.sim.mujoco_plant import (
    MUJOCO_INSTALL,
    MujocoMissingError,
    MujocoPlant,
    import_mujoco,
)
from ssmr_lab.bench.controllers import available_plants

from rosutil import MISSIONS


@pytest.fixture
def no_mujoco(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(ImportError):
        import mujoco  # noqa: F401


def _values(**over):
    return {**{s.name: s.default for s in FAKE_ROBOT_PARAMS}, **over}


def test_the_kinematic_fake_robot_needs_no_mujoco(no_mujoco):
    assert fake_robot_config(_values()).plant == "kinematic"


def test_plant_mujoco_without_mujoco_is_a_config_error_with_the_install_line(no_mujoco):
    with pytest.raises(ConfigError) as err:
        fake_robot_config(_values(plant="mujoco"))
    msg = str(err.value)
    assert msg.startswith("plant mujoco:") and MUJOCO_INSTALL in msg and "\n" not in msg
    with pytest.raises(MujocoMissingError, match="pip install mujoco"):
        MujocoPlant()
    with pytest.raises(MujocoMissingError):
        import_mujoco()


@pytest.mark.parametrize("argv, prefix", [
    (["sim", "plant"], "ssmr sim plant:"),
    (["sim", "slip"], "ssmr sim slip:"),
    (["sim", "robot", "--chi", "1.5"], "ssmr sim robot:"),
    (["bench", "adapt"], "ssmr bench adapt:"),
    (["bringup", "--plant", "mujoco", "--mission", str(MISSIONS / "paper_case1.yaml")], "--plant mujoco:"),
    (["bench", "lockstep", "--plant", "mujoco", "--mission", str(MISSIONS / "paper_case1.yaml")],
     "--plant mujoco:"),
])
def test_physics_commands_without_mujoco_stop_with_one_line(no_mujoco, capsys, argv, prefix):
    """Exit status 2 before anything starts (no node, no simulation), one line on stderr."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"ssmr: error: {prefix}") and MUJOCO_INSTALL in err[0]


def test_the_benchmark_skips_the_mujoco_plant_without_it(no_mujoco):
    plants = available_plants()
    assert plants["kinematic"] is None and plants["mujoco"].startswith("not available")


def test_with_mujoco_installed_the_plant_is_available():
    pytest.importorskip("mujoco")
    assert import_mujoco() is sys.modules["mujoco"]
    assert available_plants()["mujoco"] is None
    assert fake_robot_config(_values(plant="mujoco")).plant == "mujoco"
