# The two quick-start commands: `make demo` (set up + the live teleop loop) and `make test`.
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed
ROS2CLI := ../shared/tools/ros2cli

.PHONY: demo test lint clean

$(STAMP): requirements.txt requirements-dev.txt requirements-ray.txt setup.py package.xml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet -r requirements-dev.txt
	# Ray is optional at run time (evaluate --ray); the suite's determinism test runs on it.
	$(VENV)/bin/pip install --quiet -r requirements-ray.txt
	$(VENV)/bin/pip install --quiet --no-deps -e .
	# The real `ros2` CLI (not on PyPI) for the tests that drive the package through it.
	if [ -x $(ROS2CLI)/install ]; then $(ROS2CLI)/install $(VENV); fi
	touch $@

demo: $(STAMP)
	$(VENV)/bin/teleop --map scn --plot out/teleop_scn.png

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/python -m pytest -q

clean:
	rm -rf $(VENV) build install log out
