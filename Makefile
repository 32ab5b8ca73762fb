# pleura: `make demo` and `make test` set everything up on a fresh machine with Python 3.11.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# torch first, pinned to the CPU wheel: an unpinned torch pulls a multi-GB CUDA build.
TORCH_PIN := torch==2.13.0
EXTRAS := sim,vf,anatomy,gui,dev
DEMO_ARGS ?=

.PHONY: demo test bench lint system-deps clean kernels

$(STAMP): pyproject.toml Makefile
	@$(MAKE) --no-print-directory system-deps
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q $(TORCH_PIN)
	$(BIN)/pip install -q -e '.[$(EXTRAS)]' --config-settings editable_mode=compat
	touch $(STAMP)

# System libraries: libusb-1.0 for open3d, OSMesa for MuJoCo's offscreen rendering (the
# camera views), headless Chromium and its driver for the GUI's browser test.
system-deps:
	@missing=""; \
	ldconfig -p | grep -q 'libusb-1.0.so' || missing="$$missing libusb-1.0-0"; \
	ldconfig -p | grep -q 'libOSMesa.so' || missing="$$missing libosmesa6"; \
	command -v chromium >/dev/null || missing="$$missing chromium"; \
	command -v chromedriver >/dev/null || missing="$$missing chromium-driver"; \
	if [ -n "$$missing" ]; then \
		if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
			echo "installing system packages:$$missing"; \
			apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
		else \
			echo "please install the system packages:$$missing (e.g. sudo apt-get install$$missing)"; \
			exit 1; \
		fi; \
	fi

# numba's cache of the compiled 1 kHz kernels (seconds cold, instant once cached).
kernels: $(STAMP)
	$(BIN)/python -m services.kernels

demo: kernels
	$(BIN)/pleura demo $(DEMO_ARGS)

test: kernels
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	PLEURA_VALIDATE_SEND=1 $(BIN)/pytest -q

bench: kernels
	@for b in wire record latency follower vf fit us teleop study; do \
		echo "== pleura bench $$b"; $(BIN)/pleura bench $$b || exit 1; \
	done

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
