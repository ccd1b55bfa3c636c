# The README's two commands: `make demo` (the main job) and `make test` (the whole suite).
# Each sets itself up on a fresh Debian 12 machine: apt packages, a virtualenv in .venv/, the
# project installed into it. Re-running skips what is done and rebuilds only what changed.
SHELL := /bin/bash
.DEFAULT_GOAL := help
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip --disable-pip-version-check -q
JOBS ?= 2
OUT ?= out
CPP_BUILD := build/cpp
SOURCES := $(shell find cpp bindings python cmake -type f -not -path '*/__pycache__/*') \
           CMakeLists.txt pyproject.toml

.PHONY: help demo test setup test-cpp test-python bench bench-cpp clean

help:
	@echo "make demo   run the main job (writes tables and plots to $(OUT)/)"
	@echo "make test   run every test (C++ via ctest, Python via pytest, packaging)"
	@echo "make bench  the QP/MPC benchmark against proxsuite, DAQP, quadprog, OSQP"

build/.apt-ok: tools/apt-packages.txt tools/install-apt.sh
	@mkdir -p build
	tools/install-apt.sh
	@touch $@

$(VENV)/.deps-ok: build/.apt-ok pyproject.toml
	[ -x $(PY) ] || $(PYTHON) -m venv $(VENV)
	$(PIP) install --upgrade pip
	$(PIP) install "scikit-build-core>=0.10" "pybind11>=2.10" "numpy>=1.24" cmake ninja
	$(PY) tools/project_deps.py | xargs -d '\n' $(PIP) install
	@touch $@

$(VENV)/.installed: $(VENV)/.deps-ok $(SOURCES)
	$(PIP) install --no-build-isolation --no-deps .
	@touch $@

setup: $(VENV)/.installed

test-cpp: build/.apt-ok $(VENV)/.deps-ok
	$(VENV)/bin/cmake -S . -B $(CPP_BUILD) -G Ninja -DPIVOT_BUILD_TESTS=ON -DPIVOT_BUILD_BENCH=ON \
	  -DCMAKE_MAKE_PROGRAM=$(abspath $(VENV)/bin/ninja) -DPython_EXECUTABLE=$(abspath $(PY))
	$(VENV)/bin/cmake --build $(CPP_BUILD) -j $(JOBS)
	cd $(CPP_BUILD) && ../../$(VENV)/bin/ctest --output-on-failure -j $(JOBS)

test-python: setup
	$(PY) -m pytest

test: test-cpp test-python

demo: setup
	$(VENV)/bin/pivotcpp run sim --out $(OUT)/sim
	$(VENV)/bin/pivotcpp run exp1 --out $(OUT)/exp1
	$(VENV)/bin/pivotcpp run exp1 --plant sda5f --out $(OUT)/exp1_sda5f
	$(VENV)/bin/pivotcpp run exp2 --set exp2.sweep_step_kg=0.5 --out $(OUT)/exp2
	$(VENV)/bin/pivotcpp run exp3 --out $(OUT)/exp3

bench: setup
	$(VENV)/bin/pivotcpp bench mpc --out $(OUT)/bench

bench-cpp: test-cpp
	$(CPP_BUILD)/cpp/bench/pivot_bench_qp

clean:
	rm -rf build $(OUT)
