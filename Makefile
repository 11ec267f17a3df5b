# The two commands of the README. Both fetch MuJoCo 3.17.0 first (scripts/fetch-mujoco.sh),
# unless MUJOCO_DYNAMIC_LINK_DIR is already set.
CARGO ?= cargo

.PHONY: reproduce test mujoco build bench lint tune

mujoco:
	@./scripts/fetch-mujoco.sh

build: mujoco
	$(CARGO) build --release

## Regenerate everything in results/ (CSV, PNG, summary).
reproduce: build
	./target/release/ankle-mppi reproduce

## The one tuning protocol into results/tuning/ (about 25 minutes; reproduce reads its choices).
tune: build
	./target/release/ankle-mppi tune

## The test suite, as CI runs it.
test: mujoco
	$(CARGO) test

bench: mujoco
	$(CARGO) bench

lint: mujoco
	$(CARGO) fmt --check
	$(CARGO) clippy --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --no-deps
