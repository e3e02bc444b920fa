# sim: the native host port - core, drivers and app built for this machine,
# with the PNG writer (sim_png.c), the virtual panel and the virtual serial
# port; main.c is the command line only.
SIM        := $(BUILD)/sim/scanray-sim
SIM_SRC    := $(sort $(wildcard sim/*.c)) $(CORE_SRC) $(APP_SRC) $(DRIVERS_SRC)
SIM_INC    := $(CORE_INC) $(APP_INC) $(DRIVERS_INC) -Isim
SIM_OBJ    := $(patsubst %.c,$(BUILD)/sim/obj/%.o,$(SIM_SRC))
SIM_LIBS   := $(shell pkg-config --libs libpng 2>/dev/null || echo -lpng) -lutil
SIM_CFLAGS := $(shell pkg-config --cflags libpng 2>/dev/null) -DSR_CONFIG='"sim_config.h"'

ALL_TARGETS += $(SIM)

$(BUILD)/sim/obj/%.o: %.c sim/sim_config.h
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE $(SIM_INC) $(SIM_CFLAGS) -MMD -MP -c $< -o $@

$(SIM): $(SIM_OBJ)
	$(CC) $(CFLAGS) -o $@ $^ $(SIM_LIBS) -lm

sim: $(SIM) ## build the native simulator build/sim/scanray-sim
.PHONY: sim

-include $(SIM_OBJ:.o=.d)
