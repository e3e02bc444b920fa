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

# The C tests may use the built-in demo blob (sr_demo_blob) as a known-good scene.
$(BUILD)/tests/%: tests/c/%.c $(TEST_LIB_OBJ) $(BUILD)/sim/obj/demo_blob.o
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(WERROR) -Wno-missing-prototypes $(CFLAGS) $(TEST_SAN) -DSR_ASSERTS=1 -D_DEFAULT_SOURCE $(TEST_INC) -o $@ $< $(TEST_LIB_OBJ) $(BUILD)/sim/obj/demo_blob.o -lm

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

# libFuzzer target on the scene loader (and the renderer on what it
# accepts), ASan + UBSan; `make test` runs it for FUZZ_SECONDS over a corpus
# seeded with every compiled scene in scenes/.
CLANG ?= clang
FUZZ_SECONDS ?= 30
FUZZ_FLAGS = -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all $(CORE_INC)
FUZZ_SCENE := $(BUILD)/fuzz/fuzz_scene
FUZZ_SCENE_CORPUS := $(BUILD)/fuzz/corpus_scene

$(FUZZ_SCENE): fuzz/fuzz_scene.c $(CORE_SRC)
	@mkdir -p $(dir $@)
	$(CLANG) $(FUZZ_FLAGS) -o $@ $^

fuzz-scene: ## fuzz the scene loader for FUZZ_SECONDS (skips without clang unless SCANRAY_REQUIRE_ALL=1)
	@if ! command -v $(CLANG) >/dev/null; then \
	  if [ -n "$$SCANRAY_REQUIRE_ALL" ] && [ "$$SCANRAY_REQUIRE_ALL" != 0 ]; then echo "fuzz-scene: FAIL: $(CLANG) not found"; exit 1; fi; \
	  echo "fuzz-scene: SKIP: $(CLANG) not found"; exit 0; fi; \
	$(MAKE) --no-print-directory $(FUZZ_SCENE) && mkdir -p $(FUZZ_SCENE_CORPUS) && \
	for s in scenes/*.toml; do $(SCANRAY) compile $$s -o $(FUZZ_SCENE_CORPUS)/$$(basename $$s .toml).srb >/dev/null || exit 1; done && \
	$(FUZZ_SCENE) -max_total_time=$(FUZZ_SECONDS) -max_len=8192 -print_final_stats=1 $(FUZZ_SCENE_CORPUS) 2>&1 | \
	  grep -E "^(stat::number_of_executed_units|stat::new_units_added|==.*ERROR|SUMMARY)|runtime error|Done" ; \
	  test $${PIPESTATUS[0]} -eq 0

TEST_TARGETS += fuzz-scene
.PHONY: fuzz-scene

bench-core: ## host instructions/pixel per scene (culling on/off), core size, render-path stack and RAM
	$(VPY) tools/bench_core.py
	@echo "## Accuracy against the double-precision reference at 240x240"
	$(VPY) tests/accuracy_report.py

BENCH_TARGETS += bench-core
.PHONY: bench-core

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
# test renders through it) and both fuzz targets built once with the
# simulator's configuration (its larger limits change array sizes and the
# saturating shading path): `fuzz-simcfg` builds them, replays the saved
# reproducers (fuzz/regress_scene/) and runs each for 20000 inputs from a
# fixed seed (the same inputs on every machine).
SIM_SAN := $(BUILD)/san/scanray-sim
SIM_SAN_OBJ := $(patsubst %.c,$(BUILD)/san/obj/%.o,$(SIM_SRC))

$(BUILD)/san/obj/%.o: %.c sim/sim_config.h
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(TEST_SAN) -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE $(SIM_INC) $(SIM_CFLAGS) -MMD -MP -c $< -o $@

$(SIM_SAN): $(SIM_SAN_OBJ) $(BUILD)/sim/obj/demo_blob.o
	$(CC) $(CFLAGS) $(TEST_SAN) -o $@ $^ $(SIM_LIBS) -lm

sim-san: $(SIM_SAN) ## build the simulator under ASan and UBSan (build/san/scanray-sim)
ALL_TARGETS += $(SIM_SAN)
-include $(SIM_SAN_OBJ:.o=.d)

FUZZ_SIMCFG_FLAGS = -DSR_CONFIG='"sim_config.h"' -Isim
fuzz-simcfg: $(DEMO_BLOB_C) ## build both fuzzers with the simulator's limits, replay fuzz/regress_scene, run each for 20000 seeded inputs (skips without clang unless SCANRAY_REQUIRE_ALL=1)
	@if ! command -v $(CLANG) >/dev/null; then \
	  if [ -n "$$SCANRAY_REQUIRE_ALL" ] && [ "$$SCANRAY_REQUIRE_ALL" != 0 ]; then echo "fuzz-simcfg: FAIL: $(CLANG) not found"; exit 1; fi; \
	  echo "fuzz-simcfg: SKIP: $(CLANG) not found"; exit 0; fi; \
	mkdir -p $(BUILD)/fuzz $(FUZZ_SCENE_CORPUS) && \
	$(CLANG) $(FUZZ_FLAGS) $(FUZZ_SIMCFG_FLAGS) -o $(BUILD)/fuzz/fuzz_scene_simcfg fuzz/fuzz_scene.c $(CORE_SRC) && \
	$(CLANG) -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all $(FUZZ_SIMCFG_FLAGS) \
	  $(FUZZ_LINK_KNOBS) -Ifirmware/core $(APP_INC) -o $(BUILD)/fuzz/fuzz_link_simcfg fuzz/fuzz_link.c \
	  $(CORE_SRC) $(APP_SRC) $(DEMO_BLOB_C) && \
	for s in scenes/*.toml; do $(SCANRAY) compile $$s -o $(FUZZ_SCENE_CORPUS)/$$(basename $$s .toml).srb >/dev/null || exit 1; done && \
	$(BUILD)/fuzz/fuzz_scene_simcfg fuzz/regress_scene/* > $(BUILD)/fuzz/fuzz_scene_simcfg.log 2>&1 && \
	$(BUILD)/fuzz/fuzz_scene_simcfg -seed=1 -runs=20000 -max_len=8192 -artifact_prefix=$(BUILD)/fuzz/ \
	  $(FUZZ_SCENE_CORPUS) >> $(BUILD)/fuzz/fuzz_scene_simcfg.log 2>&1 && \
	mkdir -p $(BUILD)/fuzz/corpus_link_simcfg && \
	$(BUILD)/fuzz/fuzz_link_simcfg -seed=1 -runs=20000 -max_len=4096 -timeout=10 -artifact_prefix=$(BUILD)/fuzz/ \
	  $(BUILD)/fuzz/corpus_link_simcfg \
	  fuzz/corpus_link > $(BUILD)/fuzz/fuzz_link_simcfg.log 2>&1 \
	  && echo "fuzz-simcfg: ok" || { echo "fuzz-simcfg: FAIL (see $(BUILD)/fuzz/fuzz_*_simcfg.log)"; tail -30 $(BUILD)/fuzz/fuzz_*_simcfg.log; exit 1; }

TEST_TARGETS += fuzz-simcfg
.PHONY: sim-san fuzz-simcfg
