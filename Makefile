# Two entry points for a newcomer (see README): `make run` and `make test`.
# Both create .venv on first use and install the project into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run demo test docs lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,dask,docs]'
	touch $(STAMP)

HOST ?= 127.0.0.1
PORT ?= 8000

run: $(STAMP)
	GEODESY_HOST=$(HOST) GEODESY_PORT=$(PORT) GEODESY_LOAD_SAMPLES=1 \
		GEODESY_SAMPLE_NETWORK_DAYS=300 $(BIN)/python -m app

# The analysis of the sample is undecidable, which is right: its exit code 4 is expected.
demo: $(STAMP)
	$(BIN)/geodesy estimate data/istanbul_1997-10.csv data/istanbul_1998-03.csv
	$(BIN)/geodesy analyze data/istanbul_1997-10.csv data/istanbul_1998-03.csv || test $$? -eq 4
	@echo "(exit code 4 is expected: the Istanbul stations moved relative to each other, even"
	@echo " the last 3 fail the global test, so no stable set is found; see HISTORY above)"
	mkdir -p var
	$(BIN)/geodesy demo -o var/geodesy-demo-report.html

test: $(STAMP)
	bash tools/system_packages.sh
	$(BIN)/ruff check geodesy app tests benchmarks experiments tools
	$(BIN)/ruff format --check geodesy app tests benchmarks experiments tools
	$(BIN)/mypy
	$(BIN)/pytest

# The documentation site into site/ (warnings are errors: broken links and anchors too).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_similarity.py
	$(BIN)/python benchmarks/bench_sinex.py
	$(BIN)/python benchmarks/bench_triangulation.py

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis site
