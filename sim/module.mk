# sim: the native host port - core, drivers and app built for this machine,
# with the PNG writer (sim_png.c), the virtual panel and the virtual serial
# port; main.c is the command line only.
SIM        := $(BUILD)/sim/scanray-sim
SIM_SRC    := $(sort $(wildcard sim/*.c)) $(CORE_SRC) $(APP_SRC) $(DRIVERS_SRC)
SIM_INC    := $(CORE_INC) $(APP_INC) $(DRIVERS_INC) -Isim -I$(BUILD)/sim
SIM_OBJ    := $(patsubst %.c,$(BUILD)/sim/obj/%.o,$(SIM_SRC))
SIM_LIBS   := $(shell pkg-config --libs libpng 2>/dev/null || echo -lpng) -lutil
SIM_CFLAGS := $(shell pkg-config --cflags libpng 2>/dev/null) -DSR_CONFIG='"sim_config.h"'
DEMO_SCENE := scenes/demo.toml
DEMO_BLOB_C := $(BUILD)/sim/demo_blob.c

ALL_TARGETS += $(SIM)

# The built-in scene: scenes/demo.toml compiled by the host tool into a C
# array at build time (this needs the venv).
$(DEMO_BLOB_C): $(DEMO_SCENE) $(VENV)/.stamp $(wildcard host/scanray/*.py)
	@mkdir -p $(dir $@)
	$(SCANRAY) compile $(DEMO_SCENE) --c-array sr_demo_blob -o $@

$(BUILD)/sim/obj/%.o: %.c sim/sim_config.h
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE $(SIM_INC) $(SIM_CFLAGS) -MMD -MP -c $< -o $@

$(BUILD)/sim/obj/demo_blob.o: $(DEMO_BLOB_C)
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) -c $< -o $@

$(SIM): $(SIM_OBJ) $(BUILD)/sim/obj/demo_blob.o
	$(CC) $(CFLAGS) -o $@ $^ $(SIM_LIBS) -lm

sim: $(SIM) ## build the native simulator build/sim/scanray-sim
.PHONY: sim

-include $(SIM_OBJ:.o=.d)
