# Two commands for a newcomer: `make demo` and `make test`. Each creates .venv if missing.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test typecheck docs bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# The view extra (Rerun) too: the README's first hour records a flight for the 3D view. A venv
# made before the distribution was renamed manta-sim drops the old "manta" first (its entry
# points would register every subcommand twice).
$(STAMP): $(PY) pyproject.toml setup.py
	-@$(PY) -m pip uninstall --quiet --yes manta >/dev/null 2>&1; rm -rf manta.egg-info
	$(PY) -m pip install --quiet -e '.[test,view]'
	touch $(STAMP)

demo: $(STAMP)
	$(PY) examples/demo.py --out out

test: typecheck docs
	$(PY) -m pytest -q --durations=30

# The documentation site (mkdocs.yml: docs/ and the API reference from the docstrings) into
# out/site; --strict makes a warning (a broken link, a name that no longer exists) an error.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict

# mypy over manta, fmu and bridge ([tool.mypy] in pyproject.toml): zero errors or the test fails.
typecheck: $(STAMP)
	$(PY) -m mypy

bench: $(STAMP)
	for b in bench/*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out .manta_cache .pytest_cache
