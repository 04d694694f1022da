# Quick start: `make demo` and `make test`. Both create (or reuse) .venv first.
# Test tiers (docs/development.md): `make test-fast` (unit tests and small lattices, no long
# marches: -m "not slow", under 3 minutes on 2 cores); `make test` runs it first, then the
# slow tier (the rest: marches, fine lattices, the demo), the whole suite under 20 minutes.
# Both tiers run on two pytest-xdist workers, one per core (XDIST below).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PYTEST := $(BIN)/python -m pytest -q
# Two workers with one numba thread each (two cores, not four threads). A test module stays
# on one worker (loadfile: its module and session fixtures are built once), and the modules
# go out in collection order (--no-loadscope-reorder), which tests/conftest.py starts with the
# slow tier's longest (LONG_FIRST), so a tier does not end on one long test with a core idle.
XDIST := -n 2 --dist loadfile --no-loadscope-reorder
FAST := NUMBA_NUM_THREADS=1 $(PYTEST) -m "not slow" $(XDIST) --durations=10
SLOW := NUMBA_NUM_THREADS=1 $(PYTEST) -m slow $(XDIST) --durations=15
# The workers share the numba cache (beside the sources): numba writes each cache file to a
# unique temporary name and renames it, so concurrent readers see whole files; compiling the
# kernels first (seconds when the cache is warm) leaves the workers nothing to write.
KERNELS := @echo "make: aeroservo compile (the numba kernels: about a minute on a new cache)"; \
	$(BIN)/python -m aeroservo.cli compile --json >/dev/null

.PHONY: test test-fast test-slow browser demo lint bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

# One BLAS thread: the numba kernels already use the cores, and oversubscribed OpenBLAS
# threads made dense eigen-solves ~100x slower on a loaded 2-core machine.
export OPENBLAS_NUM_THREADS ?= 1

# The browser tests open the HTML report in headless Chromium, an operating-system package.
# Installed here when make runs as root with apt-get (Debian package `chromium`); otherwise
# one line says what to install, and those tests skip with that reason in pytest's summary
# (never under CI=true: there they fail). find_chromium is the tests' own search.
HAVE_CHROMIUM := $(BIN)/python -c "from aeroservo.report.browser import find_chromium; find_chromium()"

browser: $(STAMP)
	@$(HAVE_CHROMIUM) 2>/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "make: installing headless Chromium for the browser tests (apt-get install chromium)"; \
	    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } \
	      >/dev/null 2>&1 || echo "make: apt-get install chromium failed: the browser tests skip"; \
	  else \
	    echo "make: headless Chromium not found: install it (Debian/Ubuntu: sudo apt-get install chromium), or the browser tests skip"; \
	  fi; }

test-fast: $(STAMP) browser
	$(KERNELS)
	$(FAST)

test-slow: $(STAMP) browser
	$(KERNELS)
	$(SLOW)

# the fast tier first (stops here on a failure), then the rest
test: test-fast
	$(SLOW)

demo: $(STAMP)
	$(BIN)/aeroservo demo

lint: $(STAMP)
	$(BIN)/ruff check aeroservo tests benchmarks studies

bench: $(STAMP)
	$(BIN)/python benchmarks/uvlm_step.py
	$(BIN)/python benchmarks/flutter_sweep.py

clean:
	rm -rf $(VENV) build *.egg-info
