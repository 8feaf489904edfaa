# brace — top-level build. `make help` lists the targets.
# Every target installs what it needs (Debian packages, a pinned .venv) idempotently.

SHELL       := /bin/bash
ROOT        := $(abspath .)
VENV        := $(ROOT)/.venv
PY          := $(VENV)/bin/python
STAMPS      := $(VENV)/.stamps
PYTHON_SYS  ?= python3
JOBS        ?= $(shell nproc)

APT_PACKAGES := build-essential cmake ninja-build pkg-config python3 python3-venv python3-dev \
                gcc-arm-none-eabi libnewlib-arm-none-eabi binutils-arm-none-eabi \
                libopencv-dev libeigen3-dev libsvm-dev libsvm-tools libcmocka-dev libgtest-dev \
                qemu-system-arm clang llvm libclang-rt-14-dev iproute2 \
                nlohmann-json3-dev libyaml-cpp-dev liburdfdom-dev clang-format xvfb xdotool python3-tk

# Generated protocol code (never committed): C, C++ and Python from protocol/lcm/*.lcm, and the
# names of its constants (protocol/gen_names.py).
LCM_SOURCES := $(wildcard protocol/lcm/*.lcm)
GEN         := $(ROOT)/protocol/build
GEN_STAMP   := $(GEN)/.stamp
LCM_GEN     := $(VENV)/bin/lcm-gen
SITE        := $(VENV)/lib/python3.11/site-packages
export LCM_INCLUDE := $(SITE)/include
export LCM_CMAKE_DIR := $(SITE)/lib/lcm/cmake
export PROTOCOL_GEN := $(GEN)

.PHONY: help setup build firmware host protocol test lint format demo bench fuzz fuzz-host flash clean distclean

help:            ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | expand -t 12

setup: $(STAMPS)/venv.stamp   ## install Debian packages and the pinned .venv (idempotent)

$(STAMPS)/apt.stamp: Makefile
	@missing=$$(dpkg-query -W -f='$${Status} $${Package}\n' $(APT_PACKAGES) 2>/dev/null \
	    | awk '$$3=="installed"{print $$4}' | sort | comm -13 - <(tr ' ' '\n' <<<"$(APT_PACKAGES)" | grep . | sort)); \
	if [ -n "$$missing" ]; then \
	    echo "setup: installing Debian packages:" $$missing; \
	    sudo=""; [ "$$(id -u)" = 0 ] || sudo=sudo; \
	    $$sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -qq --no-install-recommends $$missing; \
	else echo "setup: Debian packages present"; fi
	@mkdir -p $(STAMPS) && touch $@

$(STAMPS)/venv.stamp: $(STAMPS)/apt.stamp tools/requirements.txt tools/pyproject.toml
	@test -x $(PY) || $(PYTHON_SYS) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r tools/requirements.txt
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e tools
	@echo "$(GEN)/python" > $(SITE)/brace_protocol.pth
	@mkdir -p $(STAMPS) && touch $@

protocol: $(GEN_STAMP)  ## generate C, C++ and Python code from protocol/lcm
$(GEN_STAMP): $(LCM_SOURCES) protocol/gen_names.py $(STAMPS)/venv.stamp
	rm -rf $(GEN) && mkdir -p $(GEN)/c $(GEN)/cpp $(GEN)/python
	$(LCM_GEN) -c --c-no-pubsub --c-cpath $(GEN)/c --c-hpath $(GEN)/c $(LCM_SOURCES)
	$(LCM_GEN) -x --cpp-std c++11 --cpp-hpath $(GEN)/cpp $(LCM_SOURCES)
	$(LCM_GEN) -p --ppath $(GEN)/python $(LCM_SOURCES)
	$(PY) protocol/gen_names.py $(GEN)/c/brace_names.h $(LCM_SOURCES)  # the constants' names (C and C++)
	@touch $@

firmware: $(GEN_STAMP)  ## build both firmware targets (stm32f405 ELF and the native emulator)
	$(MAKE) -C firmware -j$(JOBS) all

host: $(GEN_STAMP)      ## build the host CLI (brace) and daemon (braced)
	@test -f host/build/build.ninja || cmake -S host -B host/build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	    -Dlcm_DIR=$(LCM_CMAKE_DIR) -DPROTOCOL_GEN=$(GEN) -DLCM_INCLUDE=$(LCM_INCLUDE)
	ninja -C host/build

build: firmware host    ## build everything

test: build             ## build and run every test suite (lint first, then cmocka, ctest, pytest, sanitizers, fuzz smoke)
	$(PY) tests/run_suites.py

lint: setup             ## check the style: clang-format, ruff format and check, no function over 60 lines
	$(PY) -m brace_tools.lint

format: setup           ## apply the style: clang-format -i on C/C++, ruff format and ruff check --fix on Python
	git ls-files -z -- '*.c' '*.h' '*.cpp' '*.hpp' | xargs -0 clang-format -i
	$(PY) -m ruff format .
	$(PY) -m ruff check --fix .

demo: build             ## the end-to-end run on the emulated arm (writes out/demo/)
	$(PY) -m brace_tools.demo

bench: build            ## benchmarks, each printed as a table beside its comparison
	$(PY) -m brace_tools.bench

fuzz: build             ## libFuzzer runs of every decoder and parser (FUZZ_SECONDS=60 each)
	@rc=0; $(MAKE) -C firmware fuzz FUZZ_SECONDS=$${FUZZ_SECONDS:-60} $(if $(FUZZ_JUNIT),FUZZ_JUNIT=$(FUZZ_JUNIT)) || rc=1; \
	$(MAKE) fuzz-host FUZZ_SECONDS=$${FUZZ_SECONDS:-60} || rc=1; exit $$rc

# The host's file parsers (host/fuzz/): clang build in host/build-fuzz, then the firmware's runner.
HOST_FUZZ_BUILD   := host/build-fuzz
HOST_FUZZ_TARGETS := bg_model,calib,calib_pairs,spec,scene,components,arm_model,arm_file,plan,libsvm_dataset,svm_range,svm_model
fuzz-host: $(GEN_STAMP) ## libFuzzer runs of the host's file parsers only (FUZZ_SECONDS=60 each, HOST_FUZZ_JUNIT=file.xml)
	@test -f $(HOST_FUZZ_BUILD)/build.ninja || CC=clang CXX=clang++ cmake -S host -B $(HOST_FUZZ_BUILD) -G Ninja \
	    -DBRACE_FUZZ=ON -DPROTOCOL_GEN=$(GEN) -DLCM_INCLUDE=$(LCM_INCLUDE) >/dev/null
	nice -n 10 ninja -C $(HOST_FUZZ_BUILD) -j2 brace_fuzz
	$(PY) firmware/fuzz/run_fuzz.py --build $(HOST_FUZZ_BUILD) --regressions host/fuzz/regressions \
	    --targets $(HOST_FUZZ_TARGETS) --seconds $${FUZZ_SECONDS:-60} --suite "host fuzz smoke (libFuzzer)" \
	    $(if $(HOST_FUZZ_JUNIT),--junit $(HOST_FUZZ_JUNIT))

flash: firmware         ## flash firmware/build/stm32f405/brace-fw.elf (FLASHER=openocd|stlink|dfu, DRY_RUN=1)
	$(PY) -m brace_tools.flash --flasher $${FLASHER:-openocd} $${DRY_RUN:+--dry-run} firmware/build/stm32f405/brace-fw.elf

clean:                  ## remove build outputs (keeps .venv)
	rm -rf firmware/build host/build protocol/build out

distclean: clean        ## also remove .venv
	rm -rf $(VENV)
