# Python planner and tools: pytest over tests/python, and the planner benchmark.
.PHONY: test-python bench-planner

TEST_TARGETS  += test-python
BENCH_TARGETS += bench-planner

test-python: venv
	$(PY) -m pytest -q tests/python

bench-planner: venv
	@mkdir -p $(BUILD)/bench
	$(PY) -m ricochet.bench.planner $(BUILD)/bench/planner.md
