# itasc-dsl: `make demo` runs the paper's scenario, `make test` the whole test suite.
# Both set up their own virtual environment from nothing (Python 3.11 and gcc).

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo contacts claim2-map collision collision-mc collision-sweep uncertainty uncertainty-conveyor uncertainty-range test \
	golden lint fmt bench bench-binding fuzz sanitize montecarlo montecarlo-wide montecarlo-ray robustness \
	clean setup

setup: $(STAMP)

$(STAMP): pyproject.toml
	@echo "== setting up $(VENV) (first run downloads CasADi, Pinocchio, MuJoCo: a minute or two)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip setuptools wheel
	$(BIN)/python -m pip install --quiet -e '.[test,dev]'
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m scenarios.demo --out out

# The grasp by contact points against the synergy grasp (docs/contacts.md), ~30 s.
contacts: $(STAMP)
	$(BIN)/python -m scenarios.contacts --out out/contacts

# Collision avoidance (docs/collision.md): the head-on run with and without `avoid`, ~1 min;
# the Monte Carlo study over 200 glass placements, ~21 min on 2 idle cores (about 9.5
# placements a minute; restartable),
# refreshing docs/collision_mc.{csv,json} and its figure.
collision: $(STAMP)
	$(BIN)/python -m scenarios.collision --out out/collision

collision-mc: $(STAMP)
	$(BIN)/python -m scenarios.collision --out out/collision_mc --runs 200 --jobs 2 --doc

# The same 200 placements on `itascc sweep` (examples/sweeps/collision_mc.yaml; the
# controller's clearance as the measure, docs/collision.md), restartable.
collision-sweep: $(STAMP)
	$(BIN)/itascc sweep examples/specs/avoid_glass.itasc -d examples/sweeps/collision_mc.yaml \
		--out out/collision_sweep

# Claim 2 mapped over the table (docs/scenario.md), ~20 min; --doc refreshes docs/.
claim2-map: $(STAMP)
	$(BIN)/python -m scenarios.claim2_map --out out/claim2_map

# Geometric uncertainty (docs/uncertainty.md): the conveyor (three runs) and the range
# finder (two runs) in MuJoCo, ~2 min; DOC=1 refreshes docs/uncertainty_summary.md and
# docs/figures/uncertainty/.
uncertainty: $(STAMP)
	$(BIN)/python -m scenarios.uncertainty --out out/uncertainty $(if $(DOC),--doc)

uncertainty-conveyor: $(STAMP)
	$(BIN)/python -m scenarios.uncertainty conveyor --out out/uncertainty

uncertainty-range: $(STAMP)
	$(BIN)/python -m scenarios.uncertainty range --out out/uncertainty

test: $(STAMP)
	$(BIN)/python -m pytest -q

# Regenerate golden files on purpose; read `git diff tests/golden` before committing.
golden: $(STAMP)
	$(BIN)/python -m pytest -q --update-golden tests/test_golden.py tests/test_golden_codegen.py tests/test_infeasible.py

lint: $(STAMP)
	$(BIN)/ruff check itasc_dsl tests

fmt: $(STAMP)
	for f in specs/*.itasc; do $(BIN)/itascc fmt --in-place $$f; done

# Benchmarks (issue 6): benchmarks/results.md and results.json. Not part of `make test`.
bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[bench]'
	$(BIN)/python benchmarks/run.py
	$(BIN)/python benchmarks/lsp_latency.py --json benchmarks/lsp_latency.json
	$(BIN)/python benchmarks/bench_binding.py

# Controller.step from Python piece by piece (docs/benchmarks.md, "The binding"): about
# a minute; benchmarks/binding.{md,json}
bench-binding: $(STAMP)
	$(BIN)/python benchmarks/bench_binding.py

# The long robustness runs (docs/robustness.md): fuzz, sanitizers, Monte Carlo.
include robustness.mk

clean:
	rm -rf out build .pytest_cache
