# firmware/boards/fw.mk - builds one bare-metal image; run by boards.mk as
#   $(MAKE) -f firmware/boards/fw.mk FW_BOARD=NAME BUILD=... 
# It reads the portable modules' source lists and the board's image.mk
# (FW_ARCH, FW_SRC, FW_DEFS, FW_LDSCRIPT), and writes
# $(BUILD)/fw/NAME/firmware.elf, .bin and .map.
BUILD ?= build
VENV  ?= .venv
ARM_CC ?= arm-none-eabi-gcc
ARM_OBJCOPY ?= arm-none-eabi-objcopy
WARN = -std=c99 -Wall -Wextra -pedantic -Wshadow -Wconversion \
       -Wdouble-promotion -Wundef -Wstrict-prototypes -Wmissing-prototypes

.DEFAULT_GOAL := all
include firmware/core/module.mk firmware/app/module.mk firmware/drivers/module.mk
include firmware/boards/$(FW_BOARD)/image.mk

OUT := $(BUILD)/fw/$(FW_BOARD)
DEMO_BLOB := $(BUILD)/sim/demo_blob.c
SRC := $(CORE_SRC) $(APP_SRC) $(DRIVERS_SRC) firmware/boards/common/startup.c \
       firmware/boards/common/systick.c $(FW_SRC)
OBJ := $(patsubst %.c,$(OUT)/obj/%.o,$(SRC)) $(OUT)/obj/demo_blob.o
# Every firmware source obeys the project's warning set with -Werror; no
# float anywhere (soft-float ABI, and `make size` fails an image that links
# a soft-float helper).
CFLAGS := $(FW_ARCH) $(WARN) -Werror -O2 -g -ffunction-sections -fdata-sections \
          -fno-common -fstack-usage -fcallgraph-info=su $(FW_DEFS) $(CORE_INC) $(APP_INC) $(DRIVERS_INC) \
          -Ifirmware/boards/common
LDFLAGS := $(FW_ARCH) -nostartfiles -Wl,--gc-sections --specs=nano.specs \
           -Lfirmware/boards/common -Wl,--no-warn-rwx-segments

all: $(OUT)/firmware.elf

# The flags (panel, rotation, ...) are part of the image: rebuild on change.
$(OUT)/defs.txt: FORCE
	@mkdir -p $(dir $@)
	@echo '$(CFLAGS)' | cmp -s - $@ || echo '$(CFLAGS)' > $@

$(OUT)/obj/%.o: %.c $(OUT)/defs.txt
	@mkdir -p $(dir $@)
	$(ARM_CC) $(CFLAGS) -MMD -MP -c $< -o $@

$(OUT)/obj/demo_blob.o: $(DEMO_BLOB) $(OUT)/defs.txt
	@mkdir -p $(dir $@)
	$(ARM_CC) $(CFLAGS) -c $< -o $@

$(OUT)/firmware.elf: $(OBJ) $(FW_LDSCRIPT) firmware/boards/common/cortexm.ld
	$(ARM_CC) $(LDFLAGS) -T$(FW_LDSCRIPT) -Wl,-Map=$(OUT)/firmware.map -o $@ $(OBJ)
	$(ARM_OBJCOPY) -O binary $@ $(OUT)/firmware.bin

.PHONY: all FORCE
-include $(OBJ:.o=.d)
