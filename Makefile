# rtde_emu: two commands on a fresh machine.
#   make run   - create .venv if needed, install, start the emulator (UR3e + Hand-E scene)
#   make test  - same set-up, then the whole test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
ARGS   ?=
PYTEST_ARGS ?=
# two workers; every test that runs a robot or works in real time goes to one of them, one
# at a time (tests/conftest.py, --dist loadgroup), the in-process tests to both.
# PYTEST_JOBS=0: one process
PYTEST_JOBS ?= 2

.PHONY: run test bench clean system-deps container-check

# System packages the tests need: Chromium (live-view screenshot test) and EGL/Mesa for
# offscreen rendering of the wrist camera. Installed only when missing; needs root and apt-get.
SYSTEM_PKGS := chromium libegl1 libgl1-mesa-dri
system-deps:
	@missing=""; \
	command -v chromium >/dev/null 2>&1 || missing="$$missing chromium"; \
	ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || missing="$$missing libegl1 libgl1-mesa-dri"; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing system packages:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(SYSTEM_PKGS) >/dev/null; \
	  else \
	    echo "missing system packages:$$missing (install them as root: apt-get install$$missing)"; \
	  fi; \
	fi

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV) || { \
	  echo "python venv module missing: installing python3-venv"; \
	  apt-get update -qq && apt-get install -y -qq python3-venv && $(PYTHON) -m venv $(VENV); }
	$(BIN)/python -m pip install --disable-pip-version-check -q -e '.[test]'
	@touch $(STAMP)

# Byte-compiled up front: where the environment forbids writing bytecode
# (PYTHONDONTWRITEBYTECODE, as on some CI machines), every robot process would compile the
# package's source again (0.3-0.5 s of each start; the suite starts about 200 of them).
# Python still reads .pyc files that exist; compileall only redoes changed sources.
COMPILE := $(BIN)/python -m compileall -q rtde_emu examples >/dev/null

run: $(STAMP)
	@$(COMPILE)
	$(BIN)/rtde-emu $(ARGS)

test: $(STAMP) system-deps
	$(BIN)/ruff check rtde_emu tests bench tools examples
	$(BIN)/ruff format --check rtde_emu tests bench examples
	$(BIN)/mypy --strict rtde_emu/state.py rtde_emu/versions.py rtde_emu/geometry.py rtde_emu/protocol rtde_emu/physics
	$(BIN)/mypy rtde_emu
	@$(COMPILE)
	$(BIN)/python -m pytest -n $(PYTEST_JOBS) --dist loadgroup $(PYTEST_ARGS)

bench: $(STAMP)
	$(BIN)/python bench/rtde_timing.py

# Opt-in, not part of `make test` (about 5 min, needs root, network to Debian's mirror and PyPI):
# builds a Debian base with debootstrap, builds docker/Dockerfile on it with podman, runs the
# image and the compose files on loopback addresses and checks them with real clients; removes
# everything it made. Engine settings: docker/README.md.
CONTAINER_STAMP := $(VENV)/.container-stamp
$(CONTAINER_STAMP): $(STAMP)
	$(BIN)/python -m pip install --disable-pip-version-check -q -e '.[test,container]'
	@touch $(CONTAINER_STAMP)

container-check: $(CONTAINER_STAMP)
	@missing=""; for tool in podman runc debootstrap; do \
	  command -v $$tool >/dev/null 2>&1 || missing="$$missing $$tool"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing system packages:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	  else \
	    echo "missing:$$missing (as root: apt-get install$$missing)"; exit 1; \
	  fi; \
	fi
	RTDE_EMU_CONTAINER=1 timeout 1500 $(BIN)/python -m pytest tests/container -v -s $(PYTEST_ARGS)

clean:
	rm -rf $(VENV) build *.egg-info
