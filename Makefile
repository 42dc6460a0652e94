# ssmr_control: two commands on a fresh clone.
#   make demo   runs a paper mission over real DDS (fake robot + controller) and shows the result
#   make test   runs the test suite
# Both create .venv in the repo root and install what they need (idempotent).

PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
# DDS stays on loopback here; the nodes themselves never hard-code this.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export ROS_DOMAIN_ID ?= 23
# (the test suite picks its own domain in test/conftest.py)
export MPLBACKEND ?= Agg

.PHONY: all venv test demo soak bags clean

all: test

$(VPY):
	$(PY) -m venv $(VENV)

$(STAMP): requirements.txt setup.py | $(VPY)
	$(VPY) -m pip install -q --disable-pip-version-check --upgrade pip
	$(VPY) -m pip install -q --disable-pip-version-check -r requirements.txt
	$(VPY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

venv: $(STAMP)

# DDS tests are timing-sensitive on 2 shared cores: a failed test is run once more (it must
# pass on its own then); a real failure fails twice and stays red.
test: $(STAMP)
	$(VPY) -m pytest -q --reruns 1

demo: $(STAMP)
	$(VENV)/bin/ssmr bringup --mission config/missions/paper_case2.yaml --law robust --plot docs/figures/demo_paper_case2.png

# 200 missions back to back over DDS in lock-step; RSS of both nodes per mission (~7 min).
soak: $(STAMP)
	$(VENV)/bin/ssmr soak --missions 200

# Regenerate the sample bags in bags/ (about 4 min; see bags/README.md).
bags: $(STAMP)
	$(VENV)/bin/ssmr bag samples bags --force

clean:
	rm -rf $(VENV) build install log .pytest_cache .hypothesis
