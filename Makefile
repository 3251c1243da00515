# grasp_vision developer entry points. Every target that can start rclpy keeps DDS traffic on
# this machine: discovery range LOCALHOST, a per-run domain id, and the shared-memory Fast DDS
# profile in config/ (set here, never taken from the caller's shell).
VENV := $(CURDIR)/.venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID := $(shell echo $$(( $$$$ % 150 + 50 )))
export FASTRTPS_DEFAULT_PROFILES_FILE := $(CURDIR)/config/fastdds_localhost.xml
export RMW_IMPLEMENTATION := rmw_fastrtps_cpp

.PHONY: install test lint demo bench clean

install: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==23.2.1
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

lint: install
	$(VENV)/bin/ruff check .

test: install lint
	$(PY) -m pytest -q test

demo: install
	$(PY) -m grasp_vision.cli --demo --out out

bench: install
	$(PY) bench/detector_bench.py
	$(PY) bench/detector_quality.py
	$(PY) bench/sim_bench.py

clean:
	rm -rf $(VENV) out build install log
