# mk/sil.mk: the SIL harness (build/bin/ricochet-sil: ODE plant + SIL HAL + lockstep runner, linked with the same
# firmware library as the unit tests), the plant's fidelity tests, the end-to-end tests and the real-time bench.

# ODE_CFLAGS and ODE_LIBS come from $(BUILD)/deps.mk, written once the packages are installed (Makefile: deps).
# host code: POSIX for clock_gettime/nanosleep (only --realtime uses the clock) and M_PI
# (-Wno-double-promotion: host simulation code computes in double; the warning guards the float firmware)
SIL_CFLAGS := $(CFLAGS_COMMON) -Wno-double-promotion -D_DEFAULT_SOURCE -Isil $(ODE_CFLAGS)
SIL_BIN    := $(BUILD)/bin/ricochet-sil
SIL_PLANT_TEST := $(BUILD)/tests/sil/test_plant

# The CAN endpoint (sil/bus.h) is the CAN engineer's: it joins the build as soon as sil/bus.c exists.
SIL_BUS_SRC := $(sort $(wildcard sil/bus*.c sil/socketcand*.c sil/socketcan*.c))
ifneq ($(wildcard sil/bus.c),)
SIL_CFLAGS += -DSIL_HAVE_BUS=1
endif
SIL_CORE_SRC := sil/plant.c sil/plant_file.c sil/course.c sil/leaps.c sil/sil_hal.c sil/sil_log.c
SIL_OBJ := $(SIL_CORE_SRC:%.c=$(BUILD)/sil/%.o) $(SIL_BUS_SRC:%.c=$(BUILD)/sil/%.o)

$(BUILD)/sil/%.o: %.c $(GEN)/robot_params.h
	@mkdir -p $(@D)
	$(CC) $(SIL_CFLAGS) -MMD -MP -c $< -o $@

-include $(SIL_OBJ:.o=.d) $(BUILD)/sil/sil/main.d

# The plant's fidelity tests need no firmware: CMocka, plant.c and ODE.
$(SIL_PLANT_TEST): tests/sil/test_plant.c $(BUILD)/sil/sil/plant.o $(GEN)/robot_params.h
	@mkdir -p $(@D)
	$(CC) $(SIL_CFLAGS) $< $(BUILD)/sil/sil/plant.o -lcmocka $(ODE_LIBS) -o $@

$(SIL_BIN): $(BUILD)/sil/sil/main.o $(SIL_OBJ) $(FW_LIB)
	@mkdir -p $(@D)
	$(CC) $(SIL_CFLAGS) $^ $(ODE_LIBS) -ljansson -o $@

# The runner needs the firmware's phase machine (firmware/src/phase.c, the behaviour engineer's); until it is in
# the library only the plant and its fidelity tests build.
SIL_FW_READY := $(wildcard firmware/src/phase.c firmware/src/phase/)
HOST_TARGETS  += $(SIL_PLANT_TEST) $(if $(SIL_FW_READY),$(SIL_BIN))
TEST_TARGETS  += test-sil
BENCH_TARGETS += $(if $(SIL_FW_READY),bench-sil)

.PHONY: test-sil test-sil-plant bench-sil sil
sil: $(SIL_BIN)

test-sil-plant: $(SIL_PLANT_TEST)
	./$(SIL_PLANT_TEST)

# Fidelity first (fast, no firmware), then the end-to-end suite through the binary and the tools.
test-sil: $(SIL_PLANT_TEST) $(if $(SIL_FW_READY),$(SIL_BIN)) venv
	./$(SIL_PLANT_TEST)
	$(if $(SIL_FW_READY),$(PY) -m pytest -q tests/sil,@echo "test-sil: firmware/src/phase.c not landed yet: end-to-end SIL tests not run")

bench-sil: $(SIL_BIN) venv
	@mkdir -p $(BUILD)/bench
	$(PY) tests/sil/bench_rtf.py $(SIL_BIN) $(BUILD)/bench/sil.md
