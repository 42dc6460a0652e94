# ssmr_control: two commands on a fresh clone.
#   make demo   runs a paper mission over real DDS (fake robot + controller), shows its progress
#               and the result, and writes its figure to out/ (git-ignored)
#   make test   runs the test suite
# Both create .venv in the repo root and install what they need (idempotent): the runtime
# (ssmr_control) and, editable after it, the lab (lab/: benchmarks, tuner, paper reproduction,
# fleet, soak, sample bags), whose commands join `ssmr`.

PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
# DDS stays on loopback here; the nodes themselves never hard-code this.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export ROS_DOMAIN_ID ?= 23
# (the test suite picks its own domain in test/conftest.py)
export MPLBACKEND ?= Agg

.PHONY: all venv lint test test-fast mutation demo soak bags clean

all: test

$(VPY):
	$(PY) -m venv $(VENV)

$(STAMP): requirements.txt setup.py lab/setup.py | $(VPY)
	$(VPY) -m pip install -q --disable-pip-version-check --upgrade pip
	$(VPY) -m pip install -q --disable-pip-version-check -r requirements.txt
	$(VPY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(VPY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e lab
	touch $(STAMP)

venv: $(STAMP)

# The ament_flake8 / ament_pep257 equivalent (ruff.toml) on the package and the lab, pyflakes
# on the tests, and mypy on the pure layers and the lab's batch simulator (setup.cfg [mypy]).
lint: $(STAMP)
	$(VENV)/bin/ruff check ssmr_control lab launch setup.py
	$(VENV)/bin/ruff check --select F test
	$(VENV)/bin/mypy

# Lint, then every test once: no reruns (a flaky test is a bug to fix, not to retry). pytest runs
# on every core, one worker more than the cores (test/conftest.py): each module's DDS tests run
# in turn on one worker, on a ROS domain of that worker's own, and the DDS-free tests fill in.
# `pytest -n 0` runs everything in one process.
test: lint
	$(VPY) -m pytest -q

# The tests that start no DDS process (under a minute on two cores).
test-fast: $(STAMP)
	$(VPY) -m pytest -q -m "not dds"

# Mutation testing of core/ and control/ against the DDS-free tests (docs/testing.md; about 50
# minutes on two cores). Not part of `make test`. Prints one JSON line last.
mutation: $(STAMP)
	nice -n 15 $(VPY) test/mutation/run.py

# One line per way-point reached while it runs (about 35 s); the figure goes to out/, which git
# ignores, so the checkout stays clean.
DEMO_FIGURE := out/demo_paper_case2.png

demo: $(STAMP)
	$(VENV)/bin/ssmr bringup --mission config/missions/paper_case2.yaml --law robust --plot $(DEMO_FIGURE)

# 200 missions back to back over DDS in lock-step; RSS of both nodes per mission (~7 min).
soak: $(STAMP)
	$(VENV)/bin/ssmr soak --missions 200

# Regenerate the sample bags in bags/ (about 4 min; see bags/README.md).
bags: $(STAMP)
	$(VENV)/bin/ssmr bag samples bags --force

clean:
	rm -rf $(VENV) build install log .pytest_cache .hypothesis mutants
