# Two commands on a fresh machine: `make serve` (set up and start the service) and `make test`.
PY ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
LINTED := model service clients tests bench

.PHONY: setup serve test lint system-deps proto clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml clients/python/pyproject.toml | $(BIN)/python
	# torch first, pinned, so that pip takes the CPU build on local disk.
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[test]'
	# The client SDK is a package of its own (no torch); the CLI's --server mode and its tests use it.
	$(BIN)/pip install --quiet -e clients/python
	touch $@

setup: $(VENV)/.installed

serve: setup
	$(BIN)/graingrasp serve

# Lint and format checks, the system tools the suite drives (installed with apt when root), then
# every test; GRAINGRASP_NO_SKIPS turns a missing tool into a failure rather than a skip.
test: lint system-deps
	GRAINGRASP_NO_SKIPS=1 $(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check $(LINTED)
	$(BIN)/ruff format --check $(LINTED)

system-deps:
	.ci/system-deps

# Regenerate service/grpc/*_pb2*.py from service/grpc/graingrasp.proto (commit the result).
proto: setup
	$(BIN)/python -m service.grpc.generate

clean:
	rm -rf $(VENV) build *.egg-info
