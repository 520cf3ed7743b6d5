# Two commands for a fresh machine: `make demo` and `make test`.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
XVFB := xvfb-run -a -s "-screen 0 1920x1200x24"

$(STAMP): pyproject.toml constraints.txt
	test -x $(VENV)/bin/python || $(PY) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --disable-pip-version-check -c constraints.txt -e '.[test]'
	touch $(STAMP)

.PHONY: setup sysdeps demo test bench weights
setup: $(STAMP)

sysdeps:
	bash tools/system-deps.sh

demo: sysdeps $(STAMP)
	$(VENV)/bin/sonardesk

test: sysdeps $(STAMP)
	QT_QPA_PLATFORM=xcb $(XVFB) $(VENV)/bin/python -m pytest -q -p no:cacheprovider

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(VENV)/bin/python $$b; done
