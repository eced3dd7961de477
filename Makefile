# Everything a user or CI needs starts here. `make run` and `make test` each do the whole set-up on a fresh
# machine (a .venv with the CPU torch pinned by constraints.txt) before doing their job.
VENV   ?= .venv
PYTHON ?= python3
PY      = $(VENV)/bin/python
PIP     = $(VENV)/bin/pip install -c constraints.txt
STAMP   = $(VENV)/.installed
SUITE  ?= mismatch
PROFILE ?= smoke

.PHONY: setup run test test-long lint slow speed strips clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip wheel setuptools
	# torch first and pinned: anything that depends on torch must find the CPU build already there
	$(PIP) -q torch==2.13.0
	$(PIP) -q -e '.[dev,cluster]'
	touch $(STAMP)

run: setup
	$(PY) -m benchmarks.run --suite $(SUITE) --profile $(PROFILE)

# the fast set, on both cores (pytest-xdist; a file's tests stay in one worker, so module fixtures are built
# once); the long integration tests (whole runs, every world) follow in `make test-long`, and .ci/run runs both
test: setup
	$(PY) -m pytest -q -n 2 --dist loadfile -m "not slow and not long"

test-long: setup
	$(PY) -m pytest -q -n 2 --dist loadfile -m "long and not slow"

lint: setup
	$(VENV)/bin/ruff check .

slow: setup
	$(PY) -m pytest -q -m slow

speed: setup
	$(PY) -m benchmarks.speed envs
	$(PY) -m benchmarks.speed reward
	$(PY) -m benchmarks.speed train

clean:
	rm -rf $(VENV) .tox .pytest_cache .ruff_cache

strips: setup
	$(PY) -m envs strip voila/Road-01-v0 voila/Road-02-v0 --rigs car truck --resolution 128 --out docs/img/road_strip.png
	$(PY) -m envs strip voila/Hallway-v0 voila/Hallway-OtherFloor-v0 --rigs human robot --resolution 128 --out docs/img/hallway_strip.png
