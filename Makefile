# The two commands of the README: `make serve` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install serve test lint typecheck pytest browser bench openapi clean docker-test

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	$(BIN)/python -m service.warmup   # compile the solver's kernels into numba's cache once
	touch $(STAMP)

install: $(STAMP)

serve: $(STAMP)
	$(BIN)/caging serve

lint: $(STAMP)
	$(BIN)/ruff check solver service tests bench scripts

typecheck: $(STAMP)
	$(BIN)/mypy

# Debian's chromium for the viewer's end-to-end test (installed with apt-get when missing and we are root)
browser:
	bash scripts/ensure_chromium.sh

pytest: $(STAMP) browser
	$(BIN)/python -m pytest -q

test: lint typecheck pytest

bench: $(STAMP)
	$(BIN)/python bench/bench_solver.py

openapi: $(STAMP)
	$(BIN)/python -m service.export_openapi

# Opt-in, not part of `make test`: build the base image, the service image and Redis, run the image and the
# compose scale-out with --network host, and check each end to end (needs root or a Docker engine).
docker-test: $(STAMP)
	bash scripts/docker_test.sh

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
