# mk/takeoff.mk: the take-off planner's benchmark (its tests run with test-python: tests/python/test_takeoff.py,
# tests/python/test_leapsim.py). Per-gap figures and planning time for docs/BENCHMARKS.md and docs/takeoff.md.
.PHONY: bench-takeoff
BENCH_TARGETS += bench-takeoff

bench-takeoff: venv
	@mkdir -p $(BUILD)/bench
	$(PY) -m ricochet.bench.takeoff $(BUILD)/bench/takeoff.md
