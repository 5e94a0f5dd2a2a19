# robocage: the two commands a newcomer needs.
#   make demo   set up .venv (if needed) and run the main job on the embedded default -> out/
#   make test   set up or update .venv and run the test suite (every test, as CI does)
# Development: make test-fast (skips @slow), make lint (ruff + mypy), make docs, make bench.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test test-fast lint docs wheel bench clean venv

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,video,rl,dev,docs]"
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(PY) -m robocage demo --out out

test: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadfile

test-fast: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadfile -m "not slow"

lint: $(STAMP)
	$(PY) -m ruff check src tests benchmarks
	$(PY) -m mypy

docs: $(STAMP)
	$(PY) -m mkdocs build --strict --site-dir out/site

wheel: $(STAMP)
	rm -rf dist && $(PY) -m build --wheel --outdir dist >/dev/null

bench: $(STAMP)
	$(PY) -m benchmarks

clean:
	rm -rf out .pytest_cache dist build
