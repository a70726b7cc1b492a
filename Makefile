# omnictrl: build, demo, test, bench. Every target installs what it needs
# (a virtual environment in .venv, Python packages from PyPI, the Rust
# Cortex-M target through rustup) on first use.

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
# The Python extension is built for this machine's CPU (it is built where it
# runs); set NATIVE= to build a portable one.
NATIVE ?= -C target-cpu=native
NATIVE_DIR := $(abspath target/native)
export PYO3_PYTHON := $(abspath $(PY))

.PHONY: all demo test develop rust-test rust-lint embedded c-test py-lint py-test bench fmt clean

all: develop

$(VENV)/.deps: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q "maturin>=1.5,<2"
	touch $@

## develop: build the extension (release) and install omnictrl editable, with the dev tools and MuJoCo
develop: $(VENV)/.deps
	RUSTFLAGS="$(NATIVE)" CARGO_TARGET_DIR=$(NATIVE_DIR) $(VENV)/bin/maturin develop --release --extras dev,mujoco -q

## demo: reproduce the paper's simulation: figures, metrics and report in out/paper
demo: develop
	$(VENV)/bin/omnictrl run paper --out out/paper --force
	@echo "report: out/paper/report.html"

## test: every Rust and Python check CI runs
test: rust-lint rust-test embedded c-test develop py-lint py-test

rust-lint: $(VENV)/.deps
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings
	cargo clippy -p omnictrl-core --no-default-features -- -D warnings

rust-test: $(VENV)/.deps
	cargo test -p omnictrl-core
	cargo test -p omnictrl-core --no-default-features --lib

embedded:
	rustup target add thumbv7em-none-eabihf
	cargo build -p omnictrl-core --no-default-features --release --target thumbv7em-none-eabihf

## c-test: the C interface, from a C program linked against the static library
c-test:
	cargo build -p omnictrl-ffi --release
	$(CC) -std=c11 -Wall -Wextra -Werror -O2 -I crates/omnictrl-ffi/include \
		crates/omnictrl-ffi/tests/c_loop.c target/release/libomnictrl.a -lm -lpthread -ldl -o target/c_loop
	./target/c_loop

py-lint: develop
	$(VENV)/bin/ruff check python tests benchmarks
	$(VENV)/bin/ruff format --check python tests benchmarks
	@# every module must run on the oldest Python the package claims (requires-python)
	$(VENV)/bin/vermin -q --no-tips --violations --eval-annotations -t=3.10- python tests benchmarks

py-test: develop
	$(PY) -m pytest -q
	$(PY) -m pytest -q --doctest-modules python/omnictrl

## bench: criterion benches (native CPU) and the end-to-end Python benchmark
bench: develop
	RUSTFLAGS="$(NATIVE)" CARGO_TARGET_DIR=$(NATIVE_DIR) cargo bench -p omnictrl-core
	$(PY) benchmarks/paper.py
	$(PY) benchmarks/montecarlo.py
	$(PY) benchmarks/mujoco_speed.py

fmt:
	cargo fmt --all
	$(VENV)/bin/ruff format python tests benchmarks

clean:
	rm -rf target out $(VENV)
