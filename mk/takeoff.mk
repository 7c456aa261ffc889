# mk/takeoff.mk: the take-off planner's warm-start table and its benchmark (its tests run with test-python:
# tests/python/test_takeoff.py, tests/python/test_leapsim.py, tests/python/test_warmstart.py). Per-gap figures and
# planning time for docs/BENCHMARKS.md and docs/takeoff.md.
.PHONY: bench-takeoff takeoff-table
BENCH_TARGETS += bench-takeoff

# The warm-start table (docs/takeoff.md, 'Planning time'): generated from robot.json by the planner itself, so it
# is remade whenever either changes; plan_takeoff checks its key and falls back to the full search when it does not
# fit. Two processes (the table does not depend on how many).
TAKEOFF_TABLE := $(GEN)/takeoff_table.json
TAKEOFF_TABLE_SRC := firmware/config/robot.json tools/ricochet/params.py \
  $(addprefix tools/ricochet/plan/,takeoff.py leapsim.py catch.py model.py profiles.py warmstart.py)
takeoff-table: $(TAKEOFF_TABLE)
$(TAKEOFF_TABLE): $(TAKEOFF_TABLE_SRC) $(VENV)/.ok
	@mkdir -p $(GEN)
	$(PY) -m ricochet.plan.warmstart --out $@ --jobs 2
HOST_TARGETS += $(TAKEOFF_TABLE)
test-python test-sil: $(TAKEOFF_TABLE)

bench-takeoff: venv $(TAKEOFF_TABLE)
	@mkdir -p $(BUILD)/bench
	$(PY) -m ricochet.bench.takeoff $(BUILD)/bench/takeoff.md
