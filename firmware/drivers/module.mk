# firmware/drivers: the generic MIPI-DCS panel driver, the panel tables and
# the virtual panel decoder (portable; built into the simulator, the tests
# and the mps2-an385 firmware).
DRIVERS_SRC := firmware/drivers/sr_mipi.c firmware/drivers/sr_panels.c \
               firmware/drivers/sr_vpanel.c
DRIVERS_INC := -Ifirmware/drivers
