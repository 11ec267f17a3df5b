# The two commands of the README. Both fetch MuJoCo 3.17.0 first (scripts/fetch-mujoco.sh),
# unless MUJOCO_DYNAMIC_LINK_DIR is already set.
CARGO ?= cargo
PYTHON ?= python3
# The Python package's tests run in a virtual environment under the checkout (ignored by git),
# so that `make test` touches nothing of the user's own Python.
VENV ?= .venv
# Where the build put the `ankle-mppi` binary that `cargo test` builds (the Python tests
# compare the module's files with the command's).
TARGET_DIR ?= $(or $(CARGO_TARGET_DIR),target)

.PHONY: reproduce test mujoco build bench lint tune pytest python

mujoco:
	@./scripts/fetch-mujoco.sh

build: mujoco
	$(CARGO) build --release

## Regenerate everything in results/ (CSV, PNG, summary), then the second shipped robot's
## shortened set into results/robots/g1_ankle/.
reproduce: build
	./target/release/ankle-mppi reproduce
	./target/release/ankle-mppi reproduce --robot g1_ankle

## The one tuning protocol into results/tuning/ (about 25 minutes; reproduce reads its choices).
tune: build
	./target/release/ankle-mppi tune

## The test suite, as CI runs it: the Rust tests, then the Python package's.
test: mujoco
	$(CARGO) test
	$(MAKE) --no-print-directory pytest

## The virtual environment with what the Python tests need, from the package index by name.
$(VENV)/.ready: python/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check maturin numpy gymnasium pytest pandas
	touch $@

## The Python package built (release) into the virtual environment.
python: mujoco $(VENV)/.ready
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --release --quiet -m python/Cargo.toml

## The Python package's tests (python/tests), against the binary `cargo test` built.
pytest: python
	ANKLE_MPPI_BIN=$(abspath $(TARGET_DIR))/debug/ankle-mppi $(VENV)/bin/python -m pytest python/tests -q

bench: mujoco
	$(CARGO) bench

lint: mujoco
	$(CARGO) fmt --check
	$(CARGO) clippy --all-targets -- -D warnings
	$(CARGO) clippy -p ankle-mppi-python -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --no-deps
