# Two entry points for a fresh machine (Debian 12, Python 3.11, no ROS):
#   make demo   set up .venv and run the main job
#   make test   set up .venv and run ruff + the test suite
#   make test-quick   ruff + the tests without ROS graphs (ros) and long planning (slow)
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed

.PHONY: demo test test-quick lint bench clean

$(STAMP): requirements.txt setup.py package.xml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --disable-pip-version-check -q --upgrade pip==25.3
	$(BIN)/python -m pip install --disable-pip-version-check -q -r requirements.txt
	$(BIN)/python -m pip install --disable-pip-version-check -q --no-deps -e .
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/certgrasp demo

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q test

test-quick: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q test -m "not slow and not ros"

bench: $(STAMP)
	$(BIN)/certgrasp bench

clean:
	rm -rf $(VENV) build *.egg-info
