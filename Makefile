# make demo: set up .venv and run the main job (a calibration on the virtual machine)
# make test: set up .venv, install mbpoll and chromium if missing, run lint, types, the
# programs' layout (rotcal fmt --check) and the tests
# make bench: run the benchmarks, figures into bench/results.json and bench/results.md
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

DEMO := runs/demo
demo: $(STAMP)
	rm -rf $(DEMO)
	$(BIN)/rotcal run programs/calibrate_axis.mprog --out $(DEMO)/calibrate_axis \
		--store $(DEMO)/calibrations.sqlite
	$(BIN)/rotcal run programs/verify_gauge_block.mprog --out $(DEMO)/verify_gauge_block \
		--store $(DEMO)/calibrations.sqlite
	$(BIN)/rotcal run programs/measure_holes.mprog --out $(DEMO)/measure_holes \
		--store $(DEMO)/calibrations.sqlite
	@echo "reports: $(DEMO)/calibrate_axis/report.html $(DEMO)/verify_gauge_block/report.html $(DEMO)/measure_holes/report.html"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/rotcal fmt --check programs/   # every shipped program in its canonical layout

# the derandomized `ci` profile, as CI runs it: the same examples on every machine;
# `HYPOTHESIS_PROFILE=dev make test` explores more (and new) examples
HYPOTHESIS_PROFILE ?= ci
test: lint
	bash .ci/install-system-packages.sh
	HYPOTHESIS_PROFILE=$(HYPOTHESIS_PROFILE) $(BIN)/pytest -n auto --durations=15

bench: $(STAMP)
	$(BIN)/python -m bench.run

clean:
	rm -rf $(VENV) runs .pytest_cache .mypy_cache .hypothesis
