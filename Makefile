# trajsim: `make demo` and `make test` are all the set-up a fresh machine needs.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
# Two installs: the package with its peer planners, ruckig and toppra (what `make demo` and every
# shipped scenario run on), and with the test extras (ray, playwright, hypothesis: what
# `make test`, `bench` and `lint` need).
STAMP_DEMO := $(VENV)/.installed-demo
STAMP_TEST := $(VENV)/.installed-test
# Every install takes its versions from the lock (a pip constraints file; see README, "Versions").
LOCK   := requirements.lock
PIP    := $(BIN)/python -m pip --disable-pip-version-check
# Rerun turns its analytics off when CI is set (tests set it in tests/conftest.py).
export MUJOCO_GL ?= egl

.PHONY: demo test bench lint lock clean venv

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet -c $(LOCK) pip setuptools

# Reinstall when the package metadata or the lock changes. The editable install's "be careful with
# folders named like your package" notice is setuptools' information about a flat layout (this
# checkout's own trajsim/ is the one meant), not a problem to act on, so it is filtered out.
INSTALL := PYTHONWARNINGS="ignore:Editable installation" $(PIP) install --quiet -c $(LOCK) -e

$(STAMP_DEMO): pyproject.toml $(LOCK) | $(BIN)/python
	$(INSTALL) ".[peers]"
	touch $@

# The test install holds the demo's, so it stamps both: `make test` then `make demo` installs once.
$(STAMP_TEST): pyproject.toml $(LOCK) | $(BIN)/python
	$(INSTALL) ".[test]"
	touch $@ $(STAMP_DEMO)

venv: $(STAMP_TEST)

demo: $(STAMP_DEMO)
	$(BIN)/trajsim run scenarios/quickstart.toml --json quickstart.json --rrd quickstart.rrd

test: $(STAMP_TEST)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n 2 tests

bench: $(STAMP_TEST)
	$(BIN)/python benchmarks/run_all.py

lint: $(STAMP_TEST)
	$(BIN)/ruff check .

# Refresh the lock on purpose: resolve every extra afresh in a throw-away venv and pin what it got.
lock:
	rm -rf .lock-venv
	$(PYTHON) -m venv .lock-venv
	.lock-venv/bin/python -m pip install --quiet --upgrade pip setuptools
	.lock-venv/bin/python -m pip install --quiet ".[test,peers,bench,ray,plots]"
	{ echo "# Pinned versions of every dependency of trajsim and its extras: a pip constraints file."; \
	  echo "# Made by 'make lock' with $$(.lock-venv/bin/python -V) on $$(uname -m); installs use 'pip install -c'."; \
	  .lock-venv/bin/python -m pip freeze --all --exclude-editable | grep -v '^trajsim' | LC_ALL=C sort -f; } > $(LOCK)
	rm -rf .lock-venv build  # build/: what pip's non-editable install of this checkout left
	@echo "wrote $(LOCK): review 'git diff $(LOCK)', then run make test"

clean:
	rm -rf $(VENV) .lock-venv .pytest_cache .ruff_cache .hypothesis *.egg-info quickstart.rrd quickstart.json bench-out bench-new sweep-out
