# trajext-gym developer commands. `make demo` and `make test` set everything up on a fresh machine.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
CONSTRAINTS ?= constraints.txt
PIP_FLAGS ?=

.PHONY: setup test test-portable test-oldest benchmark demo lint type bench clean docs

$(BIN)/.installed: pyproject.toml $(CONSTRAINTS)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install $(PIP_FLAGS) --upgrade pip
	$(BIN)/python -m pip install $(PIP_FLAGS) -c $(CONSTRAINTS) -e ".[dev]"
	touch $@

setup: $(BIN)/.installed

test: setup
	$(BIN)/python -m pytest -n 2 -q

# The golden digests and the tests that compare implementations (docs/usage.md, "Determinism").
PORTABLE_TESTS ?= tests/envs/test_env_golden.py tests/test_kernels_match_python.py \
	tests/envs/test_vector_env.py tests/envs/test_env_snapshot.py tests/envs/test_env_kernels.py \
	tests/core/test_solver.py tests/test_pymath.py tests/test_portable.py \
	tests/agents/test_designators.py::test_pursuit_avoid_equals_the_numpy_reference_within_ulps \
	tests/agents/test_designators.py::test_pursuit_avoid_equals_the_reference_on_random_and_recorded_scenes \
	tests/agents/test_designators.py::test_pursuit_reproduces_the_actions_recorded_with_the_numpy_implementation \
	tests/agents/test_designators.py::test_pursuit_act_batch_rows_equal_single_decisions_and_stages

# ... under every BLAS kernel and numpy CPU-dispatch setting, against one set of digests
test-portable: setup
	PYTHON=$(BIN)/python TESTS="$(PORTABLE_TESTS) tests/test_minari.py::test_recorded_rewards_equal_a_replay_of_the_same_seed" \
		bash .ci/portable.sh

# ... with the oldest numpy the promise is tested on (its own venv; the newest is .venv's)
OLDEST_VENV ?= .venv-oldest
OLDEST_PINS ?= numpy==1.26.4 numba==0.68.1

$(OLDEST_VENV)/bin/.installed: pyproject.toml $(CONSTRAINTS)
	$(PYTHON) -m venv $(OLDEST_VENV)
	$(OLDEST_VENV)/bin/python -m pip install $(PIP_FLAGS) --upgrade pip
	$(OLDEST_VENV)/bin/python -m pip install $(PIP_FLAGS) -c $(CONSTRAINTS) $(OLDEST_PINS) -e . \
		"pytest>=8" "pytest-xdist>=3.5" "hypothesis>=6.90"
	touch $@

test-oldest: $(OLDEST_VENV)/bin/.installed
	$(OLDEST_VENV)/bin/python -c "import numpy, numba; print('numpy', numpy.__version__, 'numba', numba.__version__)"
	$(OLDEST_VENV)/bin/python -m pytest -n 2 -q -p no:cacheprovider $(PORTABLE_TESTS)

DEMO_ENV ?= TrajExt/LeaderFollow-v0
DEMO_OUT ?= runs/demo

demo: setup
	$(BIN)/python train.py --env $(DEMO_ENV) --hyperparams demo --seed 0 --out $(DEMO_OUT) --overwrite
	$(BIN)/python evaluate.py --env $(DEMO_ENV) --episodes 10 --seed 0 --model $(DEMO_OUT) \
		--json $(DEMO_OUT)/eval.json --plots $(DEMO_OUT)/plots
	$(BIN)/python examples/paper_cases.py --out $(DEMO_OUT)/paper_cases
	$(BIN)/python examples/render_episode.py --env $(DEMO_ENV) --seed 0 --steps 60 --out $(DEMO_OUT)/episode.gif
	@echo "demo outputs in $(DEMO_OUT)/ (model, eval.json, plots/, paper_cases/, episode.gif)"

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

type: setup
	$(BIN)/mypy

# The README's benchmark table and docs/results/*.json from the committed models (benchmarks/benchmark.py)
benchmark: setup
	$(BIN)/python benchmarks/benchmark.py

bench: setup
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

# The documentation site (mkdocs.yml: docs/ and an API reference from the docstrings) into site/;
# --strict makes every warning an error.
docs: setup
	$(BIN)/mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) $(OLDEST_VENV) runs/demo .pytest_cache .mypy_cache .ruff_cache

# Ray scale-out (optional, docs/ray.md): a separate venv because ray[rllib] pins
# gymnasium==1.2.2. `make test-ray` builds it when missing, then runs a real local 2-node cluster.
RAY_VENV ?= .venv-ray
RAY_BIN := $(RAY_VENV)/bin

.PHONY: setup-ray test-ray

$(RAY_BIN)/.installed: pyproject.toml $(CONSTRAINTS)
	$(PYTHON) -m venv $(RAY_VENV)
	$(RAY_BIN)/python -m pip install $(PIP_FLAGS) --upgrade pip
	$(RAY_BIN)/python -m pip install $(PIP_FLAGS) -c $(CONSTRAINTS) -e ".[ray,dev]"
	touch $@

setup-ray: $(RAY_BIN)/.installed

test-ray: setup-ray
	RAY_PYTHON=$(RAY_BIN)/python bash .ci/ray_smoke.sh

# Release check (.ci/dist_check.sh): build wheel + sdist, twine check --strict, wheel contents, then
# install the wheel alone into a fresh venv under $TMPDIR and make + reset an env from it.
.PHONY: dist-check

dist-check: setup
	PYTHON=$(BIN)/python CONSTRAINTS=$(CONSTRAINTS) bash .ci/dist_check.sh
