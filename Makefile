# Two commands do all the set-up on a fresh machine:
#   make smoke   install into .venv, run the AV smoke benchmark grid, render its report
#   make test    install into .venv, run the test suite
# make docs builds the documentation site (mkdocs --strict) into $(VENV)/site (git-ignored).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install smoke test lint docs benchmark benchmark-baseline clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet torch==2.13.0  # the CPU build on this disk, first
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

install: $(STAMP)

smoke: $(STAMP)
	$(BIN)/bench run smoke/av-main --report

test: $(STAMP)
	$(BIN)/python -m pytest -q --durations=15

lint: $(STAMP)
	$(BIN)/ruff check bench tasks methods tests

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir $(VENV)/site

benchmark: $(STAMP)
	$(BIN)/python -m pytest -o addopts="" tests/bench --benchmark-only \
		--benchmark-columns=min,median,max,rounds --benchmark-json=.benchmarks/latest.json
	$(BIN)/python tests/bench/render.py .benchmarks/latest.json reports/benchmarks

benchmark-baseline: benchmark  # keep this run as the baseline that `make benchmark` compares to
	$(BIN)/python tests/bench/render.py --baseline .benchmarks/latest.json

clean:
	rm -rf results/*/ reports/*/ .pytest_cache
