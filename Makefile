# bctoolkit: two set-up-and-go commands on a fresh machine (Debian/Ubuntu, root or sudo):
#   make demo   -> bootstraps, then runs configs/demo.yaml end to end and prints the report path
#   make test   -> bootstraps, then runs the test suite (the CI command)
#   make test-slow -> also installs headless Chromium (apt, when missing), runs the slow tests
# Bootstrapping is idempotent: system libraries are installed only when missing, the venv and
# the editable install are redone only when pyproject.toml changes.

PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.bootstrap-stamp
# System libraries that imports need: open3d -> libusb-1.0; Drake VTK (EGL) and moderngl -> EGL/GL (Mesa).
APT_PKGS := libusb-1.0-0 libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri libgomp1
# Only the slow tests need these: headless Chromium screenshots the Meshcat view.
APT_SLOW_PKGS := chromium
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
PYTEST_ARGS ?=

.PHONY: all bootstrap sysdeps sysdeps-slow demo test test-slow test-all bench lint clean

all: test

sysdeps:
	@missing=""; for p in $(APT_PKGS); do \
	  dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "[bootstrap] installing system packages:$$missing"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; \
	fi

sysdeps-slow:
	@missing=""; for p in $(APT_SLOW_PKGS); do \
	  dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "[bootstrap] installing system packages for the slow tests:$$missing"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; \
	fi

$(STAMP): pyproject.toml
	@$(MAKE) --no-print-directory sysdeps
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (Python >= 3.11)"; exit 1; }
	@[ -x $(PY) ] || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev,dist]'
	@touch $(STAMP)

bootstrap: sysdeps $(STAMP)

demo: bootstrap
	$(VENV)/bin/bctoolkit ablate configs/demo.yaml --out runs/demo

# Default run: everything but tests marked slow. Exit code 5 (no tests collected) fails too.
test: bootstrap
	@$(PY) -m pytest -q -m "not slow" $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

# The tests marked slow (end-to-end world/Ray checks, the Meshcat screenshot in Chromium).
test-slow: bootstrap sysdeps-slow
	@$(PY) -m pytest -q -m slow $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

test-all: bootstrap sysdeps-slow
	@$(PY) -m pytest -q $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

bench: bootstrap
	$(VENV)/bin/bctoolkit bench

lint: bootstrap
	$(VENV)/bin/ruff check bctoolkit tests bench examples

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
