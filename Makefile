# ricochet: one entry point.  make demo | make test | make bench | make image | make (build all)
# Each area adds its own rules in mk/<area>.mk; the shared variables live here.
SHELL     := /bin/bash
BUILD     := build
VENV      := .venv
PY        := $(VENV)/bin/python
GEN       := $(BUILD)/gen
CC        ?= gcc
CFLAGS_COMMON := -std=c99 -O2 -g -Wall -Wextra -Werror -Wshadow -Wdouble-promotion -Ifirmware/include -I$(GEN)

.PHONY: all deps venv demo test bench image clean
all: host

# Debian packages (apt-get, only the missing ones) and the pinned Python venv.
# What the build learns from installed packages (ODE's flags) is written by the same rule that installs them, into
# $(DEPS_MK), which this file includes: make remakes an included makefile first and then reads everything again, so
# no flag is asked of the machine before mk/install-deps.sh has run (issue 9: a fresh machine linked without ODE).
DEPS_MK      := $(BUILD)/deps.mk
INSTALL_DEPS ?= ./mk/install-deps.sh
deps: $(DEPS_MK)
$(DEPS_MK): mk/install-deps.sh
	@mkdir -p $(BUILD) && $(INSTALL_DEPS)
	@set -e; cflags=$$(pkg-config --cflags ode); libs=$$(pkg-config --libs ode); \
	  printf '# written by make deps after mk/install-deps.sh\nODE_CFLAGS := %s\nODE_LIBS := %s -lm\n' \
	    "$$cflags" "$$libs" > $@.tmp && mv $@.tmp $@
ifeq ($(filter clean,$(MAKECMDGOALS)),)
include $(DEPS_MK)
endif

venv: $(VENV)/.ok
$(VENV)/.ok: requirements.txt
	@test -x $(PY) || python3 -m venv $(VENV)
	@$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt
	@# The tools run from the work tree: a .pth puts tools/ on the path, a small launcher gives the command.
	@echo "$(CURDIR)/tools" > $$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/ricochet-tools.pth
	@printf '#!%s\nimport sys\nfrom ricochet.cli import main\nsys.exit(main())\n' "$(CURDIR)/$(PY)" > $(VENV)/bin/ricochet
	@chmod +x $(VENV)/bin/ricochet
	@touch $@

# The robot parameters header, generated from the one parameter file.
$(GEN)/robot_params.h: firmware/config/robot.json tools/ricochet/params.py
	@mkdir -p $(GEN)
	PYTHONPATH=tools python3 -m ricochet.params --c-header $@

TEST_TARGETS  :=
BENCH_TARGETS :=
HOST_TARGETS  :=
include $(sort $(wildcard mk/*.mk))

host: deps $(HOST_TARGETS)

test: deps venv
	@$(MAKE) -k --no-print-directory $(TEST_TARGETS)

bench: deps venv
	@rm -f $(BUILD)/bench/*.md
	@$(MAKE) --no-print-directory $(BENCH_TARGETS)
	$(PY) -m ricochet.bench.report docs/BENCHMARKS.md $(BUILD)/bench

clean:
	rm -rf $(BUILD)
