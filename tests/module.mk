# tests: C unit tests (tests/c/test_*.c, each a program linked with the
# core, app and drivers built for the host under UBSan and ASan) and the
# cross-build checks of the core.
TEST_C_SRC  := $(sort $(wildcard tests/c/test_*.c))
TEST_C_BIN  := $(patsubst tests/c/%.c,$(BUILD)/tests/%,$(TEST_C_SRC))
TEST_LIB_SRC := $(CORE_SRC) $(APP_SRC) $(DRIVERS_SRC)
TEST_SAN    ?= -fsanitize=address,undefined -fno-sanitize-recover=all
TEST_LIB_OBJ := $(patsubst %.c,$(BUILD)/tests/obj/%.o,$(TEST_LIB_SRC))
TEST_INC    := $(CORE_INC) $(APP_INC) $(DRIVERS_INC) -Itests/c

$(BUILD)/tests/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(TEST_SAN) -DSR_ASSERTS=1 $(TEST_INC) -MMD -MP -c $< -o $@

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
