# firmware/boards/cortex-m/family.mk - the Cortex-M board family: its
# toolchain, CPU flags, startup code and linker-script base. A board of the
# family includes this from its board.mk and says FW_FAMILY := cortex-m and
# FW_CPU := its -mcpu in its image.mk; fw.mk reads the FAMILY_*.cortex-m
# facts below. Another CPU family is another folder with its own family.mk
# defining the same facts under its own name.
ifndef SR_FAMILY_CORTEX_M
SR_FAMILY_CORTEX_M := 1

ARM_CC      ?= arm-none-eabi-gcc
ARM_OBJCOPY ?= arm-none-eabi-objcopy
ARM_SIZE    ?= arm-none-eabi-size
HAVE_ARM_CC := $(shell command -v $(ARM_CC) 2>/dev/null)

FAMILY_CC.cortex-m      = $(ARM_CC)
FAMILY_OBJCOPY.cortex-m = $(ARM_OBJCOPY)
# The binutils `make size` reads an image with (size, nm, objcopy).
FAMILY_BINUTILS.cortex-m = arm-none-eabi-
# Non-empty when the family's compiler is on this machine.
FAMILY_HAVE_CC.cortex-m = $(HAVE_ARM_CC)
# $(call FAMILY_ARCH.cortex-m,CPU): Thumb, soft-float ABI (no float in
# firmware/, and `make size` fails an image that links a soft-float helper).
FAMILY_ARCH.cortex-m    = -mcpu=$(1) -mthumb -mfloat-abi=soft
# The vector table, reset handler and SysTick counter every board links.
FAMILY_SRC.cortex-m    := firmware/boards/cortex-m/startup.c firmware/boards/cortex-m/systick.c
FAMILY_INC.cortex-m    := -Ifirmware/boards/cortex-m
FAMILY_LDFLAGS.cortex-m := -nostartfiles --specs=nano.specs -Lfirmware/boards/cortex-m \
                           -Wl,--no-warn-rwx-segments
# What a board's linker script INCLUDEs (found through -L above).
FAMILY_LDDEPS.cortex-m := firmware/boards/cortex-m/cortexm.ld

endif
