# dda-fenicsx: two commands do all the set-up on a fresh machine.
#   make demo   create .venv if missing, install, run the flagship demo
#   make test   same set-up, then ruff and the test suite
# Options: PYTHON=/path/to/python3.12  (interpreter used to create .venv)
#          SYSTEM_DOLFINX=1            (venv sees the system/conda DOLFINx; the
#                                       DOLFINx wheel is not installed; ADIOS2 for the
#                                       checkpoints comes from the same system/conda)
SHELL := /bin/bash
VENV ?= .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.dda-installed
DEMO ?= demos/demo_block_pull.py
PYTEST_ARGS ?=

ifeq ($(SYSTEM_DOLFINX),1)
  VENV_FLAGS := --system-site-packages
  EXTRAS := test
else
  VENV_FLAGS :=
  EXTRAS := dolfinx,test,checkpoint
endif

.PHONY: demo test test-fast lint install bench clean

$(VPY):
	@py="$$(bash .ci/find-python)" || exit 1; \
	echo "creating $(VENV) with $$py"; \
	"$$py" -m venv $(VENV_FLAGS) $(VENV)

$(STAMP): pyproject.toml | $(VPY)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -e ".[$(EXTRAS)]"
	$(VPY) -m pip install --quiet --no-deps "adios4dolfinx==0.11.0"
	@touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

test: lint
	$(VPY) -m pytest $(PYTEST_ARGS)

# the tests without the slow ones (demos, README examples, kill tests): for development
test-fast: lint
	$(VPY) -m pytest -m "not slow" $(PYTEST_ARGS)

demo: $(STAMP)
	cd demos && MPLBACKEND=Agg ../$(VPY) $(notdir $(DEMO))

bench: $(STAMP)
	$(VPY) -m pip install --quiet lemkelcp quadprog
	$(VPY) benchmarks/bench_lcp.py
	$(VPY) benchmarks/bench_increment.py
	$(VPY) benchmarks/bench_sliding.py
	$(VPY) benchmarks/bench_plasticity.py
	$(VPY) benchmarks/bench_blocks.py
	$(VPY) benchmarks/bench_rocking.py
	$(VPY) benchmarks/bench_output.py
	$(VPY) benchmarks/fuzz_lcp.py --quick

clean:
	rm -rf $(VENV) demos/output build *.egg-info
