# Two commands on a fresh machine: `make run` and `make test`. Both create .venv when missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
COBOTS ?= 3

.PHONY: install native run lint test unit integration bench dialect clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,native]'
	touch $(STAMP)

install: $(STAMP)

# The hot modules compiled with mypyc (build_native.py): a no-op while they match their sources,
# plain Python (with a message) where there is no C compiler.
native: $(STAMP)
	$(PY) build_native.py

run: native
	$(VENV)/bin/shapeshifter launch --cobots $(COBOTS)

# The linter and the dependency rules of DESIGN.md section 8 (contracts in pyproject.toml).
lint: $(STAMP)
	$(PY) -m ruff check .
	$(VENV)/bin/lint-imports

test: native lint
	$(PY) -m pytest -q tests

unit: native
	$(PY) -m pytest -q tests/unit

integration: native
	$(PY) -m pytest -q tests/integration

bench: native
	$(PY) -m bench.lockstep_rtf
	$(PY) -m bench.swarm_step
	$(PY) -m bench.radio_links
	$(PY) -m bench.radio_mesh
	$(PY) -m bench.energy_closed_loop
	$(PY) -m bench.dtn_store
	$(PY) -m bench.dtn_links

# Regenerate the committed MAVLink dialect module from its XML (tests check they agree).
dialect: $(STAMP)
	$(PY) -m pymavlink.tools.mavgen --lang=Python3 --wire-protocol=2.0 \
		--output=fsw/core/dialect/shapeshifter.py fsw/core/dialect/shapeshifter.xml

clean:
	rm -rf $(VENV) runs .pytest_cache build fsw/native.json
	find fsw sim_bridge hil -name "*.so" -delete
