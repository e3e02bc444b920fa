# stm32f411-blackpill image flags (read by firmware/boards/fw.mk).
PANEL    ?= st7789-240x240
ROTATION ?= 0
LINK_BAUD ?= 115200
SPI_HZ   ?= 0
FW_ARCH     := -mcpu=cortex-m4 -mthumb -mfloat-abi=soft
FW_SRC      := firmware/boards/stm32f411-blackpill/board.c
FW_DEFS     := -DSR_BOARD_PANEL='"$(or $(PANEL),st7789-240x240)"' \
               -DSR_BOARD_ROTATION=$(or $(ROTATION),0) -DSR_BOARD_BAUD=$(LINK_BAUD)u \
               -DSR_BOARD_SPI_HZ=$(or $(SPI_HZ),0)u
FW_LDSCRIPT := firmware/boards/stm32f411-blackpill/stm32f411.ld
