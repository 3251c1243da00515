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

# The interface package (ament_cmake) is built with CMake and installed into the venv, which
# is the ROS prefix of the Jazzy wheels: its Python module and libraries land where rclpy's
# own are found. The rosidl typesupport lookup reads AMENT_PREFIX_PATH only.
INTERFACES := grasp_vision_interfaces
INTERFACE_FILES := $(wildcard $(INTERFACES)/msg/*.msg $(INTERFACES)/srv/*.srv \
	$(INTERFACES)/action/*.action) \
	$(INTERFACES)/CMakeLists.txt $(INTERFACES)/package.xml
INTERFACE_BUILD := $(VENV)/build/$(INTERFACES)

$(STAMP): requirements.txt setup.py setup.cfg $(INTERFACE_FILES)
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==23.2.1
	$(PY) -m pip install --quiet -r requirements.txt
	rm -rf $(INTERFACE_BUILD)
	AMENT_PREFIX_PATH=$(VENV) PATH=$(VENV)/bin:$$PATH cmake -S $(INTERFACES) \
		-B $(INTERFACE_BUILD) -DCMAKE_INSTALL_PREFIX=$(VENV) -DPython3_EXECUTABLE=$(PY) \
		-DBUILD_TESTING=OFF --log-level=WARNING > $(VENV)/interfaces_build.log
	AMENT_PREFIX_PATH=$(VENV) PATH=$(VENV)/bin:$$PATH cmake --build $(INTERFACE_BUILD) -j2 \
		>> $(VENV)/interfaces_build.log
	cmake --install $(INTERFACE_BUILD) >> $(VENV)/interfaces_build.log
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

lint: install
	$(VENV)/bin/ruff check .

test: install lint
	$(PY) -m pytest -q test

# The closed loop on one lying object with a hole and one upright prism that needs paper B's
# capture: three node processes, frames, phase plots and trial JSON in out/.
DEMO_OBJECTS := config/objects/plate_hole_off.json config/objects/prism_75.json

demo: install
	$(VENV)/lib/grasp_vision/run_trials --objects $(DEMO_OBJECTS) --out out --log-dir out/logs

bench: install
	$(PY) bench/detector_bench.py
	$(PY) bench/detector_quality.py
	$(PY) bench/sim_bench.py

clean:
	rm -rf $(VENV) out build install log
