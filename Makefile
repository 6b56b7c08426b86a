# Quick start: `make demo` and `make test`. Both create .venv when it is missing.
PY ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-all install bench clean

$(STAMP): setup.py requirements/dev.txt
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	@# torch first, pinned: an open spec would download a multi-GB CUDA build.
	@$(VPY) -c "import torch" 2>/dev/null || $(VPY) -m pip install -q torch==2.13.0
	$(VPY) -m pip install -q -r requirements/dev.txt
	$(VPY) -m pip install -q --no-deps -e .
	$(VPY) -m pip check
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VPY) tools/demo.py

# pytest exits 5 when it collected no test: a broken suite, not a pass (make then fails too).
test: $(STAMP)
	@$(VPY) -m pytest -q tests; rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests" >&2; fi; exit $$rc

test-all: $(STAMP)
	$(VPY) -m pytest -q tests --runslow

bench: $(STAMP)
	$(VPY) -m pip install -q -r requirements/bench.txt
	$(VPY) tools/benchmark.py all

clean:
	rm -rf $(VENV) build *.egg-info
