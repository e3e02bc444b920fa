# Board mps2-an385: QEMU's Cortex-M3 (runs the real firmware in CI).
#   make firmware BOARD=mps2-an385 [PANEL=st7789-240x240] [ROTATION=0]
#   make qemu PORT=4444
include firmware/boards/boards.mk firmware/boards/cortex-m/family.mk
BOARD_KIND.mps2-an385 := bare-metal
BOARD_FAMILY.mps2-an385 := cortex-m
BOARD_CPU.mps2-an385 := cortex-m3
BOARD_CI.mps2-an385 := run-qemu

MPS2_ELF := $(FW)/mps2-an385/firmware.elf

fw-mps2-an385:
	+@$(call fw_make,mps2-an385)
.PHONY: fw-mps2-an385
ifneq ($(FAMILY_HAVE_CC.cortex-m),)
ALL_TARGETS += fw-mps2-an385
endif

flash-mps2-an385:
	@echo "flash: mps2-an385 runs in QEMU, there is nothing to flash: make qemu PORT=4444"
.PHONY: flash-mps2-an385
