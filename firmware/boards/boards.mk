# firmware/boards/boards.mk - what every board shares: the user-facing
# targets `firmware`, `size`, `qemu` and `flash` (each dispatching on
# BOARD) and the call that builds one bare-metal image. Included by each
# board.mk (once, whichever comes first). A CPU family's toolchain and
# flags are its family.mk (firmware/boards/cortex-m/family.mk), which its
# boards include.
ifndef SR_BOARDS_MK
SR_BOARDS_MK := 1

BOARD   ?= mps2-an385
PORT    ?= 4444
QEMU_ARM ?= qemu-system-arm
FW      := $(BUILD)/fw
# Every folder with a board.mk is a board. Each board.mk declares its facts
#   BOARD_KIND.NAME   := bare-metal | native
#   BOARD_FAMILY.NAME := a bare-metal board's CPU family, a folder of
#                        firmware/boards with a family.mk (cortex-m)
#   BOARD_CPU.NAME    := the CPU of a bare-metal board (its -mcpu)
#   BOARD_CI.NAME     := what CI does with it: run-qemu | run-emulator | build
# and the lists below are derived from them (at recipe time, once every
# board.mk has been read). A bare-metal board's memory is its linker script.
BOARDS_ALL := $(sort $(patsubst firmware/boards/%/board.mk,%,$(wildcard firmware/boards/*/board.mk)))
# A board whose bench column needs more than the mps2-an385 image adds the
# targets to BENCH_BOARD_PREREQS (made by bench-boards' recipe).
BOARDS_BARE = $(foreach b,$(BOARDS_ALL),$(if $(filter bare-metal,$(BOARD_KIND.$(b))),$(b)))
# The bare-metal boards whose family's compiler this machine has.
BOARDS_BUILDABLE = $(foreach b,$(BOARDS_BARE),$(if $(FAMILY_HAVE_CC.$(BOARD_FAMILY.$(b))),$(b)))


ifneq ($(filter $(BOARD),$(BOARDS_ALL)),$(BOARD))
$(error BOARD=$(BOARD) is not one of: $(BOARDS_ALL))
endif

firmware: fw-$(BOARD) ## build the firmware for BOARD=NAME, a folder of firmware/boards (default mps2-an385)

size: ## print flash and RAM (static and worst-case stack) of each bare-metal board image
	@$(if $(BOARDS_BUILDABLE),$(MAKE) --no-print-directory $(addprefix fw-,$(BOARDS_BUILDABLE)))
	@$(PYTHON) firmware/boards/size.py --build $(FW) $(or $(BOARDS_BUILDABLE),--no-arm)

board-facts: ## one line per board: name, kind, CPU, what CI does with it
	@$(foreach b,$(BOARDS_ALL),echo "$(b) $(or $(BOARD_KIND.$(b)),?) $(or $(BOARD_CPU.$(b)),-) $(or $(BOARD_CI.$(b)),build)";)

qemu: fw-mps2-an385 ## run the mps2-an385 firmware in QEMU (icount) with its link on socket://127.0.0.1:PORT (default 4444), client after client until Ctrl-C (ONCE=1: until the first link closes)
	$(PYTHON) firmware/boards/mps2-an385/qemu_run.py --port $(PORT) $(if $(ONCE),--once) $(FW)/mps2-an385/firmware.elf

flash: fw-$(BOARD) ## flash BOARD=NAME with its firmware as last built (the options of the last make firmware); how, per board: flash-NAME
	@$(MAKE) --no-print-directory flash-$(BOARD)

# (`sim`, the simulator's target, not $(SIM): sim/module.mk is read after
# the boards, so $(SIM) is still empty here.)
bench-boards: fw-mps2-an385 sim venv ## Cortex-M3 and Cortex-M0 instructions per pixel per scene next to the host, the RP2040's (emulated M0+) frame times and fps at each CLOCK_MHZ, full vs adaptive sampling and the progressive first picture (M3, Pico), bus vs render time per line
	@$(if $(strip $(BENCH_BOARD_PREREQS)),$(MAKE) --no-print-directory $(BENCH_BOARD_PREREQS))
	@if [ -z "$(HAVE_ARM_CC)" ] || ! command -v $(QEMU_ARM) >/dev/null; then \
	  echo "bench-boards: SKIP: needs $(ARM_CC) and $(QEMU_ARM)"; \
	else $(MAKE) --no-print-directory BUILD=$(BUILD)/m0 fw-mps2-an385 CPU=cortex-m0 >/dev/null && \
	  $(VPY) firmware/boards/bench.py --elf-m0 $(BUILD)/m0/fw/mps2-an385/firmware.elf; fi

BENCH_TARGETS += size bench-boards
.PHONY: firmware size qemu flash bench-boards board-facts

# One bare-metal image is built by a sub-make of firmware/boards/fw.mk,
# which includes the portable modules itself (the top Makefile reads the
# boards before core/ and drivers/, so their lists are not known here yet).
# $(call fw_make,BOARD) runs it; the board's image.mk holds its flags and
# options (PANEL=, ROTATION=, ... reach it from the command line or the
# environment, and fw.mk remembers them per board).
fw_make = $(MAKE) --no-print-directory -f firmware/boards/fw.mk FW_BOARD=$(1) BUILD=$(BUILD)

endif
