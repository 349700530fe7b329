# Two entry points: `make demo` (the whole job on a tiny default) and `make test`.
# Both create .venv with Python 3.12 when it is missing and install rtcn into it.
VENV ?= .venv
PYTHON312 ?= $(shell command -v python3.12 2>/dev/null || ls $$HOME/.pyenv/versions/3.12*/bin/python3.12 2>/dev/null | head -n 1)
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo test lint install system-packages

$(VENV)/.installed: pyproject.toml plugins/lerobot_policy_tcn/pyproject.toml
	@test -n "$(PYTHON312)" || { echo "Python 3.12 not found: install it (e.g. pyenv install 3.12.1) or set PYTHON312=/path/to/python3.12"; exit 1; }
	test -x $(VENV)/bin/python || $(PYTHON312) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e ".[dev,viz]"
	# The lerobot_policy_* plugin lets lerobot-train find --policy.type=tcn without the discovery flag.
	$(VENV)/bin/python -m pip install --quiet --no-deps -e plugins/lerobot_policy_tcn
	touch $@

install: $(VENV)/.installed

# Mesa's EGL and FFmpeg 5's libraries, installed when missing and this user is root, else named in one line.
# A prerequisite, not a recipe line: make checks it once per invocation (`make demo test` too).
system-packages:
	@.ci/system_packages.sh

demo: $(VENV)/.installed system-packages
	$(VENV)/bin/rtcn demo

# Two pytest workers, each file on one of them; the two-process accelerate test runs after them, alone: beside
# another worker its two gloo processes once hung past their time limit.
test: $(VENV)/.installed system-packages
	$(VENV)/bin/python -m pytest -q -n 2 --dist loadfile tests --ignore=tests/test_accelerate.py
	$(VENV)/bin/python -m pytest -q tests/test_accelerate.py

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check .
