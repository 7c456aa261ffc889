# mk/robust.mk: the robustness campaign (docs/robustness.md). Its tests run with the SIL suite
# (tests/sil/test_robust.py); `make bench` runs a small realistic campaign (bench-robust), `make robust-1000`
# the 1,000-leap one whose figures docs/robustness.md quotes.
.PHONY: bench-robust robust-1000
BENCH_TARGETS += bench-robust
ROBUST_BENCH_RUNS ?= 1000

bench-robust: $(SIL_BIN) venv
	@mkdir -p $(BUILD)/bench
	$(PY) tests/sil/bench_robust.py $(BUILD)/bench/robust.md $(ROBUST_BENCH_RUNS) $(BUILD)/robust-bench

robust-1000: $(SIL_BIN) venv
	$(VENV)/bin/ricochet robust --profile realistic --runs 1000 --seed 1 --report $(BUILD)/robust-1000
