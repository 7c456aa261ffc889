# mk/firmware.mk: the host firmware library (plain and ASan+UBSan), the CMocka unit tests, the freestanding check
# and the per-tick instruction benchmark. Every firmware/src/**/*.c joins the library, so new modules need no edit.

FW_SRC     := $(sort $(shell find firmware/src -name '*.c'))
FW_HDR     := $(wildcard firmware/include/ricochet/*.h)
FW_LIB     := $(BUILD)/lib/libricochet_fw.a
FW_LIB_SAN := $(BUILD)/lib/libricochet_fw_san.a
SAN_FLAGS  := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
CMOCKA_LIBS := -lcmocka -lm

# Host and image must compute the same bits (the PIL check, docs/firmware.md): no fused multiply-add on either
# side. ISO C mode (-std=c99) already means this for GCC; said explicitly so that -std=gnu99 or -march=native
# cannot bring contraction back.
FW_FP_FLAGS := -ffp-contract=off

FW_OBJ     := $(FW_SRC:%.c=$(BUILD)/fw/host/%.o)
FW_OBJ_SAN := $(FW_SRC:%.c=$(BUILD)/fw/san/%.o)

# Shared test helpers. A tmp_stub_<module>.c stands in for a module another engineer has not landed yet;
# mk/support-objs.sh leaves it out of every link as soon as the library defines the same symbols.
TEST_SUPPORT := $(sort $(wildcard tests/support/*.c))
TEST_SUPPORT_OBJ     := $(TEST_SUPPORT:%.c=$(BUILD)/fw/host/%.o)
TEST_SUPPORT_OBJ_SAN := $(TEST_SUPPORT:%.c=$(BUILD)/fw/san/%.o)
TEST_CFLAGS := $(CFLAGS_COMMON) -Itests/support

UNIT_SRC   := $(sort $(wildcard tests/unit/test_*.c))
UNIT_BIN     := $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/%)
UNIT_BIN_SAN := $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/san/%)

HOST_TARGETS += $(FW_LIB) $(FW_LIB_SAN) $(UNIT_BIN) $(UNIT_BIN_SAN)
TEST_TARGETS += test-unit check-freestanding

.PHONY: fw-lib test-unit check-freestanding
fw-lib: $(FW_LIB) $(FW_LIB_SAN)

$(BUILD)/fw/host/%.o: %.c | $(GEN)/robot_params.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_COMMON) $(FW_FP_FLAGS) -Itests/support -MMD -MP -c $< -o $@

$(BUILD)/fw/san/%.o: %.c | $(GEN)/robot_params.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_COMMON) $(FW_FP_FLAGS) -Itests/support $(SAN_FLAGS) -MMD -MP -c $< -o $@

.SECONDARY: $(TEST_SUPPORT_OBJ) $(TEST_SUPPORT_OBJ_SAN)
-include $(FW_OBJ:.o=.d) $(FW_OBJ_SAN:.o=.d) $(TEST_SUPPORT_OBJ:.o=.d) $(TEST_SUPPORT_OBJ_SAN:.o=.d)

$(FW_LIB): $(FW_OBJ)
	@mkdir -p $(@D)
	rm -f $@ && ar rcs $@ $^

$(FW_LIB_SAN): $(FW_OBJ_SAN)
	@mkdir -p $(@D)
	rm -f $@ && ar rcs $@ $^

# One CMocka binary per tests/unit/test_*.c, plain and sanitized, each linked with the library and the helpers.
$(BUILD)/tests/%: tests/unit/%.c $(TEST_SUPPORT_OBJ) $(FW_LIB) | $(GEN)/robot_params.h
	@mkdir -p $(@D)
	$(CC) $(TEST_CFLAGS) -MMD -MP $< $$(./mk/support-objs.sh $(FW_LIB) $(TEST_SUPPORT_OBJ)) $(FW_LIB) $(CMOCKA_LIBS) -o $@

$(BUILD)/tests/san/%: tests/unit/%.c $(TEST_SUPPORT_OBJ_SAN) $(FW_LIB_SAN) | $(GEN)/robot_params.h
	@mkdir -p $(@D)
	$(CC) $(TEST_CFLAGS) $(SAN_FLAGS) -MMD -MP $< $$(./mk/support-objs.sh $(FW_LIB_SAN) $(TEST_SUPPORT_OBJ_SAN)) $(FW_LIB_SAN) \
	  $(CMOCKA_LIBS) -o $@

-include $(UNIT_BIN:=.d) $(UNIT_BIN_SAN:=.d)

# Runs every unit test binary (plain, then sanitized); any failure fails the target, all are run first.
test-unit: $(UNIT_BIN) $(UNIT_BIN_SAN)
	@fail=0; for t in $^; do \
	  if ! ASAN_OPTIONS=detect_leaks=1 ./$$t >$$t.log 2>&1; then \
	    echo "FAIL $$t (log: $$t.log)"; tail -n 20 $$t.log; fail=1; \
	  else echo "ok   $$t ($$(grep -c '^\[       OK \]' $$t.log) cases)"; fi; \
	done; exit $$fail

# Freestanding: the sources compile with -ffreestanding, include nothing but the four allowed system headers and
# the project's own, and the library calls nothing outside itself but libm (and the memcpy/memset the compiler
# may emit for struct copies).
check-freestanding: $(FW_LIB) | $(GEN)/robot_params.h
	@for f in $(FW_SRC); do $(CC) $(CFLAGS_COMMON) -ffreestanding -fsyntax-only $$f || exit 1; done
	./mk/check-freestanding.sh $(FW_LIB)

# ---- benchmark: instructions per tick in each phase (callgrind), and the image's flash and RAM ----
TICK_BENCH := $(BUILD)/bin/tick_bench
BENCH_PLAN := $(BUILD)/bench/leap_plan.bin
BENCH_PLAN2 := $(BUILD)/bench/leap_plan_on_the_way.bin
BENCH_TARGETS += bench-firmware
.PHONY: bench-firmware

$(TICK_BENCH): tests/bench/tick_bench.c $(TEST_SUPPORT_OBJ) $(FW_LIB) | $(GEN)/robot_params.h
	@mkdir -p $(@D)
	$(CC) $(TEST_CFLAGS) $< $$(./mk/support-objs.sh $(FW_LIB) $(TEST_SUPPORT_OBJ)) $(FW_LIB) -lm -Wl,-z,now -o $@

# -z now: no lazy symbol binding inside the counted ticks. A 2.6 m level leap planned by the planner (falls back to plan_builder's plan if the planner is unavailable), flown twice: from gripper a, then from gripper b.
bench-firmware: $(TICK_BENCH) image image-pil
	@mkdir -p $(BUILD)/bench
	-$(VENV)/bin/ricochet takeoff --d 2.6 --h 0 --plan-id 26 --out $(BENCH_PLAN) >/dev/null
	-$(VENV)/bin/ricochet takeoff --d 2.6 --h 0 --plan-id 27 --after $(BENCH_PLAN) --out $(BENCH_PLAN2) >/dev/null
	valgrind --tool=callgrind --combine-dumps=yes --callgrind-out-file=$(BUILD)/bench/tick.callgrind \
	  $(TICK_BENCH) $(BUILD)/bench/tick.log $(BENCH_PLAN) 20 $(BENCH_PLAN2) 2>$(BUILD)/bench/tick.valgrind.log
	{ echo "Image (\`make image\`, \`arm-none-eabi-size -A\`; flash = vectors + .text + .data load image, RAM = .data + .bss,"; \
	  echo "plus the 4 KiB reserved stack; targets flash <= 64 KiB, static RAM <= 16 KiB):"; echo; \
	  echo "| image | flash | static RAM | RAM with stack |"; echo "|---|---|---|---|"; \
	  ./mk/image-size.sh $(IMG)/ricochet_stm32f4.elf --md; \
	  ./mk/image-size.sh $(IMG)/ricochet_pil_netduinoplus2.elf --md; } > $(BUILD)/bench/image-size.txt
	python3 tests/bench/tick_report.py $(BUILD)/bench/tick.callgrind $(BUILD)/bench/tick.log \
	  $(BUILD)/bench/image-size.txt $(BUILD)/bench/firmware.md "make bench-firmware"
