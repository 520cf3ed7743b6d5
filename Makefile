# Two commands for a fresh machine: `make demo` and `make test`.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
XVFB := xvfb-run -a -s "-screen 0 1920x1200x24"

$(STAMP): pyproject.toml constraints.txt
	test -x $(VENV)/bin/python || $(PY) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --disable-pip-version-check -c constraints.txt -e '.[test]'
	touch $(STAMP)

.PHONY: setup sysdeps demo live-demo test bench weights
setup: $(STAMP)

sysdeps:
	bash tools/system-deps.sh

demo: sysdeps $(STAMP)
	$(VENV)/bin/sonardesk

# a simulated vehicle publishing on tcp/127.0.0.1:7447 and the window recording it (the vehicle stops with the window)
live-demo: sysdeps $(STAMP)
	$(VENV)/bin/sonardesk vehicle pool-x --frames 100 & VEH=$$!; \
	trap "kill $$VEH 2>/dev/null" EXIT; \
	$(VENV)/bin/sonardesk --connect tcp/127.0.0.1:7447 --record live-demo-$$(date +%Y%m%d-%H%M%S).sonardesk

test: sysdeps $(STAMP)
	QT_QPA_PLATFORM=xcb $(XVFB) $(VENV)/bin/python -m pytest -q -p no:cacheprovider

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(VENV)/bin/python $$b; done
