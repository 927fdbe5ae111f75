# Two commands on a fresh machine: `make serve` (set up and start the service) and `make test`.
PY ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: setup serve test lint proto clean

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

test: setup
	$(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check model service clients tests

# Regenerate service/grpc/*_pb2*.py from service/grpc/graingrasp.proto (commit the result).
proto: setup
	$(BIN)/python -m service.grpc.generate

clean:
	rm -rf $(VENV) build *.egg-info
