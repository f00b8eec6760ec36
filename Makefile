# The README's two commands: `make demo` (the main job) and `make test` (the test suite).
# Each installs what it needs (libllvm19 from apt, a virtual environment with the package)
# and runs with DRJIT_LIBLLVM_PATH pointing at libLLVM 19.
SHELL := /bin/bash
VENV ?= .venv
OUT ?= out/validate
PYTEST_ARGS ?=
LLVM = export DRJIT_LIBLLVM_PATH="$${DRJIT_LIBLLVM_PATH:-$$(bash .ci/libllvm.sh)}"

.PHONY: demo test test-all test-wheel lint format setup bench clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml .ci/setup.sh
	bash .ci/setup.sh $(VENV)
	touch $@

demo: setup
	@$(LLVM); $(VENV)/bin/pyrosynth validate --suite default --out $(OUT)

test: setup
	@$(LLVM); $(VENV)/bin/python -m pytest $(PYTEST_ARGS)

test-all: setup
	@$(LLVM); $(VENV)/bin/python -m pytest -m "slow or not slow" $(PYTEST_ARGS)

# The wheel, installed with its dependencies into a fresh virtual environment and run outside the checkout.
test-wheel: setup
	@$(LLVM); $(VENV)/bin/python -m pytest -m slow tests/test_packaging.py $(PYTEST_ARGS)

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	bash .ci/mypy.sh $(VENV)

format: setup
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

bench: setup
	@$(LLVM); for b in benchmarks/bench_*.py; do echo "== $$b"; $(VENV)/bin/python $$b || exit 1; done

clean:
	rm -rf out .pytest_cache
