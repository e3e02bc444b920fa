# firmware/core: the portable renderer. Built here for the host (into the
# simulator and the C unit tests) and cross-built by the `cross` check.
CORE_SRC := $(sort $(wildcard firmware/core/*.c))
CORE_INC := -Ifirmware/core
