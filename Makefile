# motion_cueing: set-up, demo, tests and benchmark.
#   make demo   - create .venv (Python 3.12), install, run the default scenario (case 1A,
#                 then the JSBSim 737 V1 cut)
#   make test   - the whole test suite
#   make bench  - speed and memory benchmarks, figures and JSON in out/bench/
#   make scenarios - every JSBSim flight scenario through the simulator, a report each
#   make flightgear - the real FlightGear through flight_bridge_node (needs fgfs)
#   make compare - the three cueing algorithms compared (docs/mpc.md)
SHELL := /bin/bash
.DEFAULT_GOAL := demo

VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT := out

# Every ROS process started from here stays on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_LOG_DIR := $(CURDIR)/$(OUT)/roslog
export MPLBACKEND := Agg
export PYTHONDONTWRITEBYTECODE := 1
export NUMBA_CACHE_DIR := $(CURDIR)/$(OUT)/numba_cache
# A domain of its own for this make run unless the caller chose one.
export ROS_DOMAIN_ID ?= $(shell echo $$(( ( $$$$ % 90 ) + 5 )))

# Found only when needed (lazy '='): a working 3.12 on PATH, else in pyenv.
PY312 = $(shell scripts/find_python312.sh 2>/dev/null)

$(STAMP): requirements.txt requirements-test.txt setup.py package.xml
	$(if $(PY312),,$(error no Python 3.12 interpreter found (looked on PATH and in pyenv): install Python 3.12 and retry))
	@if [ ! -x $(PY) ] || ! $(PY) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))'; then \
	  echo "creating $(VENV) with $(PY312)"; rm -rf $(VENV); $(PY312) -m venv $(VENV) || exit 1; \
	fi
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt -r requirements-test.txt
	$(PY) -m pip install -q --disable-pip-version-check --no-deps -e .
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	@mkdir -p $(OUT) $(ROS_LOG_DIR)
	$(PY) -m motion_cueing.offline.demo --out $(OUT)/demo

test: $(STAMP)
	@mkdir -p $(OUT) $(ROS_LOG_DIR)
	$(PY) -m pytest -q test

bench: $(STAMP)
	@mkdir -p $(OUT)/bench $(ROS_LOG_DIR)
	$(PY) -m bench --out $(OUT)/bench

scenarios: $(STAMP)
	@mkdir -p $(OUT)/scenarios $(ROS_LOG_DIR)
	$(PY) -m motion_cueing.flight.run_scenarios --out $(OUT)/scenarios

# The full OMCT sheet (10 tests x 12 frequencies) of the three algorithms, offline core.
omct: $(STAMP)
	@mkdir -p $(OUT)/omct
	$(VENV)/bin/motion_cueing_omct --out $(OUT)/omct --algorithm all

# Adaptive, classical and MPC cueing compared on the maneuvers the MPC was not designed
# on, with the packaged parameters and after tuning (docs/mpc.md; about 25 minutes).
compare: $(STAMP)
	@mkdir -p $(OUT)/comparison $(ROS_LOG_DIR)
	$(PY) -m bench.algorithm_comparison --out $(OUT)/comparison --variants

# The real FlightGear (fgfs on PATH or in /usr/games) into two flight_bridge_node processes,
# native and generic outputs compared; skips without fgfs. Not part of make test (minutes).
flightgear: $(STAMP)
	@mkdir -p $(OUT) $(ROS_LOG_DIR)
	MOTION_CUEING_FLIGHTGEAR=1 $(PY) -m pytest -q -s test/nodes/test_flightgear_real.py

clean:
	rm -rf $(OUT)

.PHONY: venv demo test bench scenarios omct compare flightgear clean
