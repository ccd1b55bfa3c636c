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

.PHONY: help demo test setup test-cpp test-python bench bench-cpp sanitize fuzz clean

help:
	@echo "make demo   run the main job (writes tables and plots to $(OUT)/)"
	@echo "make test   run every test (C++ via ctest, Python via pytest, packaging)"
	@echo "make bench  the QP/MPC benchmark against proxsuite, DAQP, quadprog, OSQP"
	@echo "make sanitize  the C++ tests under ASan+UBSan, the threaded ones under TSan"
	@echo "make fuzz      replay the fuzz corpora, then fuzz URDF and config $(FUZZ_SECONDS) s each"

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

# A commit reinstalls too, so that result.json's "commit" names the one the package was built from.
$(VENV)/.installed: $(VENV)/.deps-ok $(SOURCES) $(wildcard .git/logs/HEAD)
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

# Rates over seeds (the sensors' draws), in $(JOBS) worker processes. exp2 exits 1 when the
# paper's Table 2 pattern does not hold in its rates: that is a result (out/exp2/table2.md says
# which row), reported here; a run that stops before writing its table fails the demo.
demo: setup
	$(VENV)/bin/pivotcpp run sim --out $(OUT)/sim
	$(VENV)/bin/pivotcpp run exp1 --seeds 10 --workers $(JOBS) --out $(OUT)/exp1
	$(VENV)/bin/pivotcpp run exp1 --plant sda5f --seeds 5 --workers $(JOBS) --out $(OUT)/exp1_sda5f
	$(VENV)/bin/pivotcpp run exp1 --plant mujoco --seeds 5 --workers $(JOBS) --out $(OUT)/exp1_mujoco
	$(VENV)/bin/pivotcpp run exp1 --plant mujoco-sda5f --seeds 5 --workers $(JOBS) --out $(OUT)/exp1_mujoco_sda5f
	rm -f $(OUT)/exp2/table2.md
	$(VENV)/bin/pivotcpp run exp2 --seeds 10 --workers $(JOBS) --set exp2.sweep_step_kg=0.5 \
	  --out $(OUT)/exp2 || { [ $$? -eq 1 ] && [ -f $(OUT)/exp2/table2.md ] && \
	  echo "make demo: the paper's Table 2 pattern does not hold in these rates ($(OUT)/exp2/table2.md)"; }
	$(VENV)/bin/pivotcpp run exp3 --seeds 5 --workers $(JOBS) --out $(OUT)/exp3

bench: setup
	$(VENV)/bin/pivotcpp bench mpc --out $(OUT)/bench

bench-cpp: test-cpp
	$(CPP_BUILD)/cpp/bench/pivot_bench_qp

# --- make sanitize, make fuzz (docs/reliability.md) ---------------------------------------------
# The C++ tests built with PIVOT_SANITIZE: all but packaging (it installs and rebuilds a consumer)
# under ASan + UBSan in build/asan; the executables that start threads (ctest label "threads")
# under TSan in build/tsan. A report aborts its test (halt_on_error, -fno-sanitize-recover).
# Left out: tests whose assertion is a wall-clock budget the instrumented code cannot meet on two
# shared cores (the controller ticking at 500 Hz; a second synthetic scene rendered and detected
# within 5 s under ASan); make test runs them uninstrumented.
SAN_WALL_CLOCK := ^ControllerLoop\.DeliversCommandsAtTheRateAndAllocatesNothing$$
ASAN_SKIP := ^packaging\.|$(SAN_WALL_CLOCK)|^VisionLoop\.DeliversEstimatesAndFlagsStaleOnes$$
SAN_CMAKE = $(VENV)/bin/cmake -G Ninja -DCMAKE_MAKE_PROGRAM=$(abspath $(VENV)/bin/ninja) \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPIVOT_BUILD_TESTS=ON
SAN_CTEST = $(abspath $(VENV)/bin/ctest) --output-on-failure
ASAN_OPTS := halt_on_error=1:detect_leaks=1:detect_stack_use_after_return=1
ASAN_OPTS := $(ASAN_OPTS):check_initialization_order=1:strict_init_order=1
ASAN_ENV = ASAN_OPTIONS=$(ASAN_OPTS) UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
TSAN_ENV = TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1

sanitize: build/.apt-ok $(VENV)/.deps-ok
	$(SAN_CMAKE) -S . -B build/asan -DPIVOT_SANITIZE=address,undefined
	$(ASAN_ENV) $(VENV)/bin/cmake --build build/asan -j $(JOBS)
	cd build/asan && $(ASAN_ENV) $(SAN_CTEST) -j $(JOBS) -E '$(ASAN_SKIP)'
	$(SAN_CMAKE) -S . -B build/tsan -DPIVOT_SANITIZE=thread
	$(TSAN_ENV) $(VENV)/bin/cmake --build build/tsan -j $(JOBS) --target pivot_threaded_tests
	cd build/tsan && $(TSAN_ENV) $(SAN_CTEST) -L threads -E '$(SAN_WALL_CLOCK)'

# Fuzzing, bounded: first every input of tests/fuzz/corpus once (a regression fails here, the same
# way every time), then FUZZ_SECONDS of new inputs per target. New coverage goes to build/fuzz/work,
# a crash's reproducer to build/fuzz/artifacts: keep it in the corpus once the bug is fixed.
# Both targets read the sources (the kinematics compiled in, config.py imported): no install.
FUZZ_SECONDS ?= 45
FUZZ_DIR := build/fuzz
FUZZ_ARGS = -max_total_time=$(FUZZ_SECONDS) -timeout=10 -print_final_stats=1
FUZZ_URDF = LSAN_OPTIONS=suppressions=tests/fuzz/lsan.supp $(FUZZ_DIR)/fuzz_urdf

fuzz: $(VENV)/.deps-ok
	CXX=clang++ $(VENV)/bin/cmake -S tests/fuzz -B $(FUZZ_DIR) -G Ninja \
	  -DCMAKE_MAKE_PROGRAM=$(abspath $(VENV)/bin/ninja)
	$(VENV)/bin/cmake --build $(FUZZ_DIR) -j $(JOBS)
	$(FUZZ_URDF) tests/fuzz/corpus/urdf/*
	$(PY) tests/fuzz/fuzz_config.py tests/fuzz/corpus/config/*
	mkdir -p $(FUZZ_DIR)/work/urdf $(FUZZ_DIR)/work/config $(FUZZ_DIR)/artifacts
	$(FUZZ_URDF) $(FUZZ_DIR)/work/urdf tests/fuzz/corpus/urdf $(FUZZ_ARGS) \
	  -dict=tests/fuzz/urdf.dict -artifact_prefix=$(FUZZ_DIR)/artifacts/urdf-
	$(PY) tests/fuzz/fuzz_config.py $(FUZZ_DIR)/work/config tests/fuzz/corpus/config $(FUZZ_ARGS) \
	  -artifact_prefix=$(FUZZ_DIR)/artifacts/config-

clean:
	rm -rf build $(OUT)
