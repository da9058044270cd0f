# Two entry points: `make study` (main job) and `make test` (lint, types, tests); `make docs`
# builds the documentation site into site/.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
# Exact versions (with hashes) of every dependency of the study and the tests, so that a study's
# figures do not move with the day's releases; pyproject.toml keeps the loose ranges for library
# users. `make lock` regenerates it after a change of the dependencies.
LOCK := requirements.lock
UV_VERSION := 0.13.15
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml $(LOCK) | cksum | cut -d' ' -f1)

.PHONY: setup test study lint bench clean browser lock docs

$(BIN)/python:
	$(PYTHON) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml $(LOCK)
	$(BIN)/python -m pip install --quiet --require-hashes -r $(LOCK)
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

# The lock of pyproject.toml's dependencies with the [test] and [docs] extras, for Python 3.11 on
# Linux.
lock: $(BIN)/python
	$(BIN)/python -m pip install --quiet uv==$(UV_VERSION)
	$(BIN)/uv pip compile pyproject.toml --extra test --extra docs --python-version 3.11 \
	  --python-platform x86_64-manylinux_2_28 --generate-hashes --quiet -o $(LOCK)

setup: $(STAMP)

# Debian's headless Chromium for the report test (root on these machines).
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	  || echo "warning: could not install chromium; the browser test will be skipped"; }

lint: setup
	$(BIN)/ruff check src tests bench
	$(BIN)/ruff format --check src tests bench
	$(BIN)/mypy src/pcm_phm
	$(BIN)/python tools/check_layers.py

test: setup browser lint
	$(BIN)/python -m pytest -m "not slow"

# The tests marked slow (studies of their own: ~6 min on 2 cores); `make test` leaves them out.
.PHONY: test-slow
test-slow: setup
	$(BIN)/python -m pytest -m slow

study: setup
	$(BIN)/pcm-phm study --out study-output

# The documentation site (mkdocs.yml) into site/ (open site/index.html); --strict: a warning (a
# broken link, a docstring mkdocstrings cannot read) fails the build.
docs: setup
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

bench: setup
	$(BIN)/python -m pip install --quiet -e '.[bench]'
	$(BIN)/python bench/simulator_speed.py

clean:
	rm -rf $(VENV) study-output site .pytest_cache
