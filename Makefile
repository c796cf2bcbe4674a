# Two commands for a fresh machine: `make demo` and `make test`; everything else is for developers.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(VENV)/bin/pip
# constraints.txt holds every exact version; torch is installed first and alone (the CPU wheel)
TORCH  := $(shell grep -m1 '^torch==' constraints.txt)
STAMP  := $(VENV)/.installed
# RPLAN is read from a path, never shipped: the environment wins, else the shared copy if present.
ERGOSHORT_RPLAN ?= $(abspath $(firstword $(wildcard ../shared/rplan/rplan_tell2design.zip)))
export ERGOSHORT_RPLAN
DATA   ?= data/rplan
JOBS   ?= 2

.PHONY: setup demo test test-fast test-browser notebooks figures book data lab train-cpu reproduce-gpu clean
LAB_STAMP := $(VENV)/.lab-installed
LAB_SETTINGS := $(VENV)/share/jupyter/lab/settings

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet $(TORCH)
	$(PIP) install --quiet -c constraints.txt -e ".[dev,export]"
	touch $(STAMP)

# JupyterLab on notebooks/: the .py notebooks open as notebooks with the project's kernel.
$(LAB_STAMP): $(STAMP) .jupyter/lab-overrides.json
	$(PIP) install --quiet -c constraints.txt -e ".[dev,export,notebook]"
	mkdir -p $(LAB_SETTINGS)
	cp .jupyter/lab-overrides.json $(LAB_SETTINGS)/overrides.json
	touch $(LAB_STAMP)

lab: $(LAB_STAMP)
	$(VENV)/bin/jupyter lab --notebook-dir=notebooks $(if $(filter 0,$(shell id -u)),--allow-root)

BOOK_STAMP := $(VENV)/.book-installed
$(BOOK_STAMP): $(STAMP)
	$(PIP) install --quiet -c constraints.txt -e ".[dev,export,book]"
	touch $(BOOK_STAMP)

# The companion as a static site (Sphinx + myst-nb): the executed notebooks of `make figures`
# and docs/, in build/book; it opens from disk, with MathJax from its package.
book: $(BOOK_STAMP)
	$(PY) book/build.py

# A real browser (headless Chromium) drives notebooks 03 and 08 in that JupyterLab, then reads the book.
test-browser: $(LAB_STAMP) book
	$(PY) tests/browser/check_lab.py
	$(PY) tests/browser/check_book.py

demo: setup
	$(PY) -m ergoshort demo

test: setup
	MPLBACKEND=Agg $(PY) -m pytest -n $(JOBS) --doctest-modules ergoshort data_prep tests
	$(MAKE) notebooks

test-fast: setup
	MPLBACKEND=Agg $(PY) -m pytest -n $(JOBS) -m "not slow and not rplan" tests

# Notebook CI mechanics (docs/notebooks.md): py:percent -> ipynb -> papermill (smoke) -> nbval-lax.
notebooks: setup
	VENV=$(VENV) notebooks/run_all.sh smoke

# Full settings on the prepared data: executed notebooks in build/notebooks-full, figures/ refreshed.
figures: setup $(DATA)/manifest.json
	$(PY) notebooks/warm_cache.py     # both models' plans decoded side by side, for notebooks 05 and 09
	VENV=$(VENV) notebooks/run_all.sh full
	$(PY) -m ergoshort demo --out figures/demo.png --force   # make figures owns figures/
	$(PY) -m ergoshort.evaluation.results    # the README's results block, from figures/table_results*.json

data: $(DATA)/manifest.json

# prepared once; remove $(DATA) (or run data_prep with --force) to prepare again
$(DATA)/manifest.json: | setup
	@if [ -z "$(ERGOSHORT_RPLAN)" ]; then \
	  echo "RPLAN not found. Request it from the RPLAN authors (http://staff.ustc.edu.cn/~fuxm/projects/DeepLayout/)"; \
	  echo "and set ERGOSHORT_RPLAN to the Tell2Design colour zip, a raw RPLAN PNG folder or Graph2Plan's data.mat."; \
	  exit 2; fi
	$(PY) -m data_prep rplan --source "$(ERGOSHORT_RPLAN)" --out $(DATA) --workers $(JOBS)

# The shipped models: both `cpu` runs one after the other (10,827 steps each: 47 + 61 min on 2 cores), then exported.
train-cpu: setup
	@for obj in ce ergo; do \
	  $(PY) -m ergoshort train --preset cpu --objective $$obj --data $(DATA) --out runs/cpu-$$obj --set threads=$(JOBS) \
	  && $(PY) -m ergoshort export runs/cpu-$$obj $$obj || exit 1; done

# The paper-scale rows on a GPU within a wall budget (data prepared here first: make data).
BUDGET ?= 10
reproduce-gpu: setup $(DATA)/manifest.json
	$(PY) -m ergoshort reproduce --preset paper --budget-minutes $(BUDGET) --device cuda --data $(DATA) --out build/reproduce-gpu

clean:
	rm -rf build .pytest_cache
