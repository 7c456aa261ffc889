# mk/demo.mk: `make demo` flies the default course of bars in the SIL over CAN and writes report/ (docs/demo.md);
# `make bench-demo` times that traverse (build/bench/demo.md); `make bench-course` measures the course figures of
# the report (course speed, time to the first release, time per leap, shoulder work per metre; build/bench/course.md).
# The demo's end-to-end test, tests/sil/test_traverse.py, runs with the SIL suite (test-sil).
DEMO_COURSE ?= sil/courses/default.json
DEMO_REPORT ?= report
DEMO_CMD     = $(VENV)/bin/ricochet traverse --course $(DEMO_COURSE) --report $(DEMO_REPORT)

BENCH_TARGETS += bench-demo bench-course
.PHONY: bench-demo bench-course

demo: deps venv host
	$(DEMO_CMD)

bench-demo: deps venv host
	@mkdir -p $(BUILD)/bench
	$(PY) tests/sil/bench_demo.py $(BUILD)/bench/demo.md $(DEMO_COURSE)

bench-course: deps venv host
	@mkdir -p $(BUILD)/bench
	$(PY) tests/sil/bench_course.py $(BUILD)/bench/course.md $(DEMO_COURSE)
