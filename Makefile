# make setup: a .venv (python3.12) with the project and its test extras, on the pinned simulator stack.
# make test:  setup if needed, then the whole test suite (offline, CPU).
# make demo:  setup if needed, then train + evaluate on the sample data shipped in examples/.
SHELL := /bin/bash
VENV := .venv
STAMP := $(VENV)/.installed
# python3.12 on PATH, else a pyenv-installed one (a pyenv shim can exist without the version active).
PYTHON ?= $(shell for p in python3.12 $(wildcard $(HOME)/.pyenv/versions/3.12*/bin/python3.12) /usr/local/bin/python3.12 /usr/bin/python3.12; do \
	$$p -c 'import sys; assert sys.version_info[:2] == (3, 12)' >/dev/null 2>&1 && echo $$p && break; done)
export OMP_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1
export MUJOCO_GL ?= egl
export HF_HUB_OFFLINE ?= 1
export WANDB_MODE ?= disabled

.PHONY: setup test demo clean

setup: $(STAMP)

# constraints.txt pins the simulator stack the results were measured on (MuJoCo's version changes the episodes).
$(STAMP): pyproject.toml constraints.txt scripts/setup-system.sh
	@if [ -z "$(PYTHON)" ]; then echo "error: python3.12 not found (lerobot 0.6 needs Python 3.12); set PYTHON=/path/to/python3.12" >&2; exit 1; fi
	bash scripts/setup-system.sh
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q -U pip
	$(VENV)/bin/python -m pip install -q -c constraints.txt -e ".[test]"
	touch $(STAMP)

test: setup
	$(VENV)/bin/python -m pytest

demo: setup
	bash scripts/demo.sh

clean:
	rm -rf $(VENV) outputs .pytest_cache
