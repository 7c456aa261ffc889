# tests/vcan/vcan.mk (included by mk/can.mk): the SocketCAN tests, run for real inside the QEMU guest.
VCAN_PLAN := $(BUILD)/vcan/plan.bin

$(VCAN_PLAN): tools/ricochet/plan/takeoff.py firmware/config/robot.json | venv
	@mkdir -p $(@D)
	$(PY) -m ricochet takeoff --d 2.5 --h -0.5 --plan-id 37 --out $@ >/dev/null

test-vcan: $(CAN_NODE) $$(SIL_BIN) $(VCAN_PLAN) venv
	tests/vcan/vm.sh --timeout 900 -- python -m pytest -q -p no:cacheprovider tests/vcan/test_vcan.py \
	  tests/vcan/test_vcan_e2e.py
