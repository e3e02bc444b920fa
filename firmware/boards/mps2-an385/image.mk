# mps2-an385 image flags (read by firmware/boards/fw.mk).
# Options (NAME=default), set with make firmware BOARD=mps2-an385 NAME=value:
FW_OPTIONS  := PANEL=st7789-240x240 ROTATION=0
FW_ARCH     := -mcpu=cortex-m3 -mthumb -mfloat-abi=soft
FW_SRC      := firmware/boards/mps2-an385/board.c firmware/boards/common/semihost.c
FW_DEFS      = -DSR_BOARD_PANEL='"$(PANEL)"' -DSR_BOARD_ROTATION=$(ROTATION)
FW_LDSCRIPT := firmware/boards/mps2-an385/mps2.ld
