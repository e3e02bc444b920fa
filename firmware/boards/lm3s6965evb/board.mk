# Board lm3s6965evb: QEMU's Stellaris LM3S6965 EVB (Cortex-M3) with its
# emulated SSD0323 128x64 4-bit grey OLED on SSI0 - a second panel family
# through the same driver, checked headless with QMP screendump.
#   make firmware BOARD=lm3s6965evb
#   make qemu-oled PORT=4444
include firmware/boards/boards.mk firmware/boards/cortex-m/family.mk
BOARD_KIND.lm3s6965evb := bare-metal
BOARD_FAMILY.lm3s6965evb := cortex-m
BOARD_CPU.lm3s6965evb := cortex-m3
BOARD_CI.lm3s6965evb := run-qemu

fw-lm3s6965evb:
	+@$(call fw_make,lm3s6965evb)

qemu-oled: fw-lm3s6965evb ## run the lm3s6965evb firmware (SSD0323 OLED) in QEMU, link on socket://127.0.0.1:PORT, client after client (ONCE=1: one)
	$(PYTHON) firmware/boards/mps2-an385/qemu_run.py --machine lm3s6965evb --port $(PORT) \
	  $(if $(ONCE),--once) $(FW)/lm3s6965evb/firmware.elf

flash-lm3s6965evb:
	@echo "flash: lm3s6965evb runs in QEMU, there is nothing to flash: make qemu-oled PORT=4444"
.PHONY: fw-lm3s6965evb qemu-oled flash-lm3s6965evb
ifneq ($(FAMILY_HAVE_CC.cortex-m),)
ALL_TARGETS += fw-lm3s6965evb
endif
