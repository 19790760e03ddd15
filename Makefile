# jaxwalk -- every target sets up its own virtual environment on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml constraints.txt | cksum | cut -d' ' -f1)
ROBOT ?= coman
SPEEDS ?= 0.5:0.9
REPEATS ?= 4
POPSIZE ?= 100
GENERATIONS ?= 200
SEED ?= 0
DURATION ?= 60
PARAMS ?= robots/$(ROBOT)/params/natural.json
OUT ?= out
export PYTHONUNBUFFERED := 1
export MUJOCO_GL ?= egl

.PHONY: venv test test-all demo sweep report bench clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[test]'
	@$(BIN)/python tools/check_render.py || $(MAKE) --no-print-directory render-deps
	rm -f $(VENV)/.installed-*
	touch $@

venv: $(STAMP)

# Offscreen rendering needs an EGL or OSMesa library; install Mesa's where apt can.
render-deps:
	@if command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ]; then \
	  apt-get install -y -q libegl1 libgl1 libosmesa6 >/dev/null 2>&1 || \
	  { apt-get update -q >/dev/null && apt-get install -y -q libegl1 libgl1 libosmesa6 >/dev/null; }; \
	else echo "note: install libegl1 or libosmesa6 for videos"; fi

# Test files spread over WORKERS processes (pytest-xdist, a file per worker so the compiled
# functions its tests share are built once): the suite is mostly XLA compiles, one core each.
WORKERS ?= 2
PYTEST = $(BIN)/python -m pytest -q -n $(WORKERS) --dist loadfile --durations=15 tests

test: $(STAMP)
	$(PYTEST)

# Every per-robot repetition too (tests/conftest.py SLOW): about twice as long as `make test`.
test-all: $(STAMP)
	JAXWALK_SLOW_TESTS=1 $(PYTEST)

demo: $(STAMP)
	$(BIN)/jaxwalk demo --params $(PARAMS) --out $(OUT)

# make sweep ROBOT=coman SPEEDS=0.5:0.9 [REPEATS=4 POPSIZE=100 GENERATIONS=200 SEED=0 DURATION=60]
#   [DEVICES=n] [SWEEP_OUT=folder] [PATIENCE=30] [INIT=gh10|params.json SIGMA=0.2 TRIALS=1]
#   (default folder sweeps/ROBOT/vLOW-HIGH-rREPEATS; the shipped sweeps' commands: sweeps/README.md)
# make sweep RESUME=sweeps/coman/v0.5-0.9-r4 [GENERATIONS=n]   continues a stopped sweep
sweep: $(STAMP)
ifdef RESUME
	$(BIN)/jaxwalk sweep --resume $(RESUME) $(if $(filter command line,$(origin GENERATIONS)),--generations $(GENERATIONS)) $(if $(DEVICES),--devices $(DEVICES))
else
	$(BIN)/jaxwalk sweep --robot $(ROBOT) --speeds $(SPEEDS) --repeats $(REPEATS) --popsize $(POPSIZE) \
	  --generations $(GENERATIONS) --seed $(SEED) --duration $(DURATION) \
	  $(if $(DEVICES),--devices $(DEVICES)) $(if $(SWEEP_OUT),--out $(SWEEP_OUT)) \
	  $(if $(PATIENCE),--patience $(PATIENCE)) $(if $(INIT),--init $(INIT)) \
	  $(if $(SIGMA),--sigma $(SIGMA)) $(if $(TRIALS),--trials $(TRIALS))
endif

report: $(STAMP)
	$(BIN)/jaxwalk report $(PARAMS) --out $(OUT)/report

bench: $(STAMP)
	$(BIN)/python bench/bench_rollout.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
