# tests: C unit tests (tests/c/test_*.c, each a program linked with the
# core, app and drivers built for the host under UBSan and ASan) and the
# cross-build checks of the core.
TEST_C_SRC  := $(sort $(wildcard tests/c/test_*.c))
TEST_C_BIN  := $(patsubst tests/c/%.c,$(BUILD)/tests/%,$(TEST_C_SRC))
TEST_LIB_SRC := $(CORE_SRC) $(APP_SRC) $(DRIVERS_SRC) tests/c/sr_test_support.c
TEST_SAN    ?= -fsanitize=address,undefined -fno-sanitize-recover=all
TEST_LIB_OBJ := $(patsubst %.c,$(BUILD)/tests/obj/%.o,$(TEST_LIB_SRC))
TEST_INC    := $(CORE_INC) $(APP_INC) $(DRIVERS_INC) -Itests/c

$(BUILD)/tests/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(TEST_SAN) -DSR_ASSERTS=1 $(TEST_INC) -MMD -MP -c $< -o $@

# The C tests may use the built-in demo blob (sr_demo_blob, part of the app)
# as a known-good scene.
$(BUILD)/tests/%: tests/c/%.c $(TEST_LIB_OBJ)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(WERROR) -Wno-missing-prototypes $(CFLAGS) $(TEST_SAN) -DSR_ASSERTS=1 -D_DEFAULT_SOURCE $(TEST_INC) -o $@ $< $(TEST_LIB_OBJ) -lm

test-c: $(TEST_C_BIN) ## run the C unit tests (under ASan and UBSan)
	@set -e; for t in $(TEST_C_BIN); do echo "== $$t"; $$t; done

-include $(TEST_LIB_OBJ:.o=.d)

# Cross builds of the core: warning-free with -Werror for Cortex-M0, M3 and
# AVR; the M0 objects must not reference soft-float helpers.
CROSS_DIR := $(BUILD)/cross
ARM_CC ?= arm-none-eabi-gcc
AVR_CC ?= avr-gcc
CROSS_CORE_FLAGS = $(WARN) -Werror -Os -ffunction-sections -fdata-sections $(CORE_INC)

cross: ## cross-build the core for cortex-m0/m3 and avr (skips a missing compiler unless SCANRAY_REQUIRE_ALL=1)
	@tools/cross_check.sh "$(CROSS_DIR)" "$(ARM_CC)" "$(AVR_CC)" "$(CROSS_CORE_FLAGS)" $(CORE_SRC)

TEST_TARGETS += test-c cross
.PHONY: test-c cross

# The quick subset: the C unit tests and every Python test not marked slow
# (tests/pytest.ini lists the markers); `make test` still runs them all.
test-quick: all venv test-c ## the C unit tests and the fast Python tests (pytest -m "not slow")
	$(VPY) -m pytest -q -m "not slow" tests

.PHONY: test-quick

bench-core: ## host instructions/pixel per scene (culling on/off), core size, render-path stack and RAM
	$(VPY) tools/bench_core.py
	@echo "## Accuracy against the double-precision reference at 240x240"
	$(VPY) tests/accuracy_report.py

BENCH_TARGETS += bench-core
.PHONY: bench-core

bench-mesh: venv ## a mesh's host time (read, tree, pack) and blob bytes a face, 5k and 100k faces
	$(VPY) tools/bench_mesh.py

BENCH_TARGETS += bench-mesh
.PHONY: bench-mesh

models: venv ## write the generated mesh models of scenes/models/ again (tools/gen_models.py)
	$(VPY) tools/gen_models.py
.PHONY: models

CPPCHECK ?= cppcheck
lint: venv ## ruff over every Python file; cppcheck over the portable C (core, app, drivers)
	$(VENV)/bin/ruff check host tests tools fuzz firmware
	@if ! command -v $(CPPCHECK) >/dev/null; then \
	  if [ -n "$$SCANRAY_REQUIRE_ALL" ] && [ "$$SCANRAY_REQUIRE_ALL" != 0 ]; then echo "lint: FAIL: $(CPPCHECK) not found"; exit 1; fi; \
	  echo "lint: SKIP cppcheck: $(CPPCHECK) not found"; exit 0; fi; \
	$(CPPCHECK) --std=c99 --enable=warning,portability,performance --inline-suppr --quiet \
	  --error-exitcode=1 -USR_CONFIG $(CORE_INC) $(APP_INC) $(DRIVERS_INC) \
	  $(CORE_SRC) $(APP_SRC) $(DRIVERS_SRC) && echo "lint: cppcheck clean"

TEST_TARGETS += lint
.PHONY: lint

# The simulator built under ASan + UBSan (the shading-overflow regression
# test renders through it).
SIM_SAN := $(BUILD)/san/scanray-sim
SIM_SAN_OBJ := $(patsubst %.c,$(BUILD)/san/obj/%.o,$(SIM_SRC))

$(BUILD)/san/obj/%.o: %.c sim/sim_config.h
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(TEST_SAN) -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE $(SIM_INC) $(SIM_CFLAGS) -MMD -MP -c $< -o $@

$(SIM_SAN): $(SIM_SAN_OBJ)
	$(CC) $(CFLAGS) $(TEST_SAN) -o $@ $^ $(SIM_LIBS) -lm

sim-san: $(SIM_SAN) ## build the simulator under ASan and UBSan (build/san/scanray-sim)
ALL_TARGETS += $(SIM_SAN)
-include $(SIM_SAN_OBJ:.o=.d)
.PHONY: sim-san
