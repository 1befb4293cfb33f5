# Two commands do everything on a fresh machine (Python 3.11, CPU):
#   make run    install from the lock (first use only), then the default job: snakemake all (smoke profile)
#   make test   install from the lock (first use only), then the tests
SHELL := /bin/bash
PYTHON ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CORES ?= 2
UV_VERSION ?= 0.13.15
export PATH := $(abspath $(BIN)):$(PATH)
export GIT_PYTHON_REFRESH := quiet
export PYTHONHASHSEED := 0

.PHONY: install run test test-fast lock align dvc-gen clean-results help
help:
	@sed -n '1,4p' Makefile; echo; echo "other targets: install test-fast lock align dvc-gen clean-results"

$(STAMP): environment.lock pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) (set PYTHON=python3.x)"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@# uv installs the lock (hash-checked, byte-compiled) in ~45 s where pip takes ~120 (reports/bench_make_run.json);
	@# pip does it when uv cannot be had or fails (for example an index only pip's config knows)
	{ $(BIN)/python -m pip install -q uv==$(UV_VERSION) && $(BIN)/uv pip install -q --python $(BIN)/python \
	    --require-hashes --no-deps --compile-bytecode -r environment.lock; } \
	  || $(BIN)/python -m pip install -q --require-hashes --no-deps -r environment.lock
	$(BIN)/python -m pip install -q --no-deps torch==2.13.0
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .
	$(BIN)/python -m pip check
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/snakemake all --cores $(CORES)
	$(BIN)/fbg align

# -n: pytest-xdist workers (one per core; --dist loadfile keeps a file's tests, and so its module
# fixtures, on one worker). Most tests use one core, so two workers fill the 2-core CI machine.
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(CORES) --dist loadfile --durations=30

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

lock:
	$(BIN)/python -m pip install -q uv==$(UV_VERSION)
	$(BIN)/python -m pip freeze --all | grep -viE '^(-e |torch==|uv==|pip==|fullbody)' > /tmp/fbg-reqs.in
	$(BIN)/python -m uv pip compile /tmp/fbg-reqs.in --no-deps --generate-hashes --python-version 3.11 \
	  --python-platform x86_64-manylinux_2_28 --no-header --no-annotate -o /tmp/fbg.lock
	{ sed -n '1,/^# Regenerate/p' environment.lock; cat /tmp/fbg.lock; } > environment.lock.new && mv environment.lock.new environment.lock

align: $(STAMP)
	$(BIN)/fbg align

dvc-gen: $(STAMP)
	$(BIN)/fbg dvc-gen

clean-results:
	rm -rf results/smoke
