# Every target creates and uses .venv itself: a fresh clone needs only python3 (>= 3.11).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# the planning kernels, compiled into numba's cache at install (again after an edit of one)
KERNELS := $(VENV)/.kernels
KERNEL_SOURCES := ssm/planners/jit.py ssm/planners/warm_up.py ssm/planners/kernels.py \
	ssm/planners/evasive_kernels.py ssm/planners/curve_kernels.py ssm/planners/pomcp_kernels.py

.PHONY: demo test bench lint figures clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# about 70 s of one core once, instead of in the first run of every planner (and of every
# sweep worker); harmless where the cache cannot be written (docs/performance.md "First run")
$(KERNELS): $(STAMP) $(KERNEL_SOURCES)
	$(BIN)/python -m ssm.planners.warm_up
	touch $(KERNELS)

# the project's bytecode, written at install: where PYTHONDONTWRITEBYTECODE is set Python
# would otherwise compile its ~60 modules from source at every start (0.15 s of a run)
BYTECODE := $(VENV)/.bytecode
SOURCES := $(wildcard ssm/*.py ssm/*/*.py flight/*.py mission/*.py aircraft/*.py)
$(BYTECODE): $(STAMP) $(SOURCES)
	$(BIN)/python -m compileall -q ssm flight mission aircraft
	touch $(BYTECODE)

demo: $(KERNELS) $(BYTECODE)
	@echo "The thesis's chapter 4 case study with the heuristic reactive planner."
	$(BIN)/ssm run examples/chapter4_case_study.toml --planner reactive --seed 1 --out runs/demo

test: $(KERNELS) $(BYTECODE)
	$(BIN)/python -m pytest -q

bench: $(KERNELS) $(BYTECODE)
	$(BIN)/python benchmarks/run_all.py

# docs/figures/ redrawn: every study's figure from its committed store (nothing recomputed),
# and the case studies' run figures and replay from fresh runs (docs/figures.md)
STORES := aircraft_scale10 fig4_18 fig5_8 fig5_9 fig6_5 fig6_12 fig6_13 fig6_14 fig6_15 fig6_16 \
	turning_radius turning_radius_ch5 turning_radius_path_models
figures: $(KERNELS)
	for s in $(STORES); do $(BIN)/ssm plot docs/results/$$s.sqlite --out docs/figures || exit 1; done
	$(BIN)/python examples/studies/anytime.py docs/results/anytime_ch4.sqlite \
		docs/results/anytime_ch4_pomcp.sqlite docs/results/anytime_ch4_hybrid.sqlite \
		docs/results/anytime_ch4_greedy.sqlite --out docs/figures/anytime_ch4.png
	$(BIN)/ssm run examples/chapter4_case_study.toml --planner reactive --seed 1 --out runs/figures/ch4 --quiet
	$(BIN)/ssm run examples/chapter4_case_study.toml --planner reactive --seed 1 --vehicle dubins \
		--set agents.turn_radius=20 --out runs/figures/ch4_dubins --quiet
	$(BIN)/ssm run examples/chapter5_case_study.toml --seed 1 --out runs/figures/ch5 --quiet
	$(BIN)/ssm run examples/chapter6_random_case_study.toml --seed 1 --out runs/figures/ch6 --quiet
	cp runs/figures/ch4/arena.png docs/figures/chapter4_arena.png
	cp runs/figures/ch4/belief.png docs/figures/chapter4_belief.png
	cp runs/figures/ch4_dubins/arena.png docs/figures/chapter4_dubins_arena.png
	cp runs/figures/ch5/occupancy.png docs/figures/chapter5_occupancy.png
	cp runs/figures/ch5/uncertainty.png docs/figures/chapter5_uncertainty.png
	cp runs/figures/ch6/arena.png docs/figures/chapter6_arena.png
	$(BIN)/ssm animate runs/figures/ch4 --out docs/figures/chapter4_replay.gif --speed 20 --fps 8 --dpi 80 --quiet

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) runs .pytest_cache
