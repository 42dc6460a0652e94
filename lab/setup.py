"""The lab of ssmr_control: what studies the controller, apart from what runs a robot.

``ssmr_lab`` holds the benchmarks and the tuner, the paper reproduction and its stability maps
(the batch simulator), the fleet scale studies, the soak, the sample-bag generation and the slip
sweep. It imports the runtime
(``ssmr_control``, installed first); the runtime never imports it. Its commands join ``ssmr``
through the ``ssmr_control.commands`` entry-point group. ``make venv`` installs it editable;
``colcon build`` skips this directory (``COLCON_IGNORE``).
"""

from setuptools import find_packages, setup

setup(
    name="ssmr_lab",
    version="0.1.0",
    packages=find_packages(include=["ssmr_lab", "ssmr_lab.*"]),
    package_data={"ssmr_lab.paper": ["*.md"]},
    install_requires=["ssmr_control"],
    zip_safe=True,
    maintainer="ssmr_control developers",
    maintainer_email="ssmr-control@example.org",
    description="The lab of ssmr_control: benchmarks, tuner, paper reproduction, fleet studies.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "ssmr_control.commands": [
            "bag_samples = ssmr_lab.cli.samples:register",
            "bench = ssmr_lab.cli.bench:register",
            "fleet = ssmr_lab.cli.fleet:register",
            "sim_region = ssmr_lab.cli.region:register",
            "sim_reproduce = ssmr_lab.cli.reproduce:register",
            "sim_robot = ssmr_lab.cli.robot:register",
            "sim_slip = ssmr_lab.cli.slip:register",
            "soak = ssmr_lab.cli.soak:register",
            "tune = ssmr_lab.cli.tune:register",
        ],
    },
)
