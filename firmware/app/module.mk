# firmware/app: the device program (command loop over the link, boot scene,
# render -> panel, frame streaming). Portable; boards and the simulator link
# APP_SRC and provide the seams of sr_app.h.
APP_SRC := $(sort $(wildcard firmware/app/*.c))
APP_INC := -Ifirmware/app
