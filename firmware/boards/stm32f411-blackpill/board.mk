# Board stm32f411-blackpill: WeAct Black Pill (STM32F411CE, 25 MHz HSE).
#   make firmware BOARD=stm32f411-blackpill [PANEL=...] [ROTATION=0] [LINK_BAUD=115200]
# (LINK_BAUD=921600 captures 8x faster; then give the host --baud 921600)
#   make flash BOARD=stm32f411-blackpill [FLASH_TOOL=dfu-util|st-flash]
# Built (and size-checked) in CI; flashing and running need the board.
include firmware/boards/boards.mk
BOARD_KIND.stm32f411-blackpill := bare-metal
BOARD_CPU.stm32f411-blackpill := cortex-m4
BOARD_CI.stm32f411-blackpill := build

F411_BIN := $(FW)/stm32f411-blackpill/firmware.bin
FLASH_TOOL ?= dfu-util
LINK_BAUD ?= 115200

fw-stm32f411-blackpill: $(BUILD)/sim/demo_blob.c
	@$(call fw_make,stm32f411-blackpill) LINK_BAUD=$(LINK_BAUD)

# dfu-util: hold BOOT0, tap NRST, release BOOT0 (the ROM bootloader's DFU
# on the USB-C port), then flash; st-flash: an ST-Link on SWDIO/SWCLK.
flash-stm32f411-blackpill:
ifeq ($(FLASH_TOOL),st-flash)
	@command -v st-flash >/dev/null || { echo "flash: st-flash not found (apt-get install stlink-tools)"; exit 2; }
	st-flash --reset write $(F411_BIN) 0x08000000
else
	@command -v dfu-util >/dev/null || { echo "flash: dfu-util not found (apt-get install dfu-util)"; exit 2; }
	dfu-util -a 0 -d 0483:df11 -s 0x08000000:leave -D $(F411_BIN)
endif

.PHONY: fw-stm32f411-blackpill flash-stm32f411-blackpill
ifneq ($(HAVE_ARM_CC),)
ALL_TARGETS += fw-stm32f411-blackpill
endif
