# firmware/app: the device program (command loop over the link, boot scene,
# render -> panel, frame streaming). Portable; boards and the simulator link
# APP_SRC and provide the seams of sr_app.h.
APP_SRC := $(sort $(wildcard firmware/app/*.c))
APP_INC := -Ifirmware/app

# The boot scene, sr_demo_blob.c, is scenes/demo.toml compiled by the host
# tool and checked in, so that no image needs Python to build; this target
# regenerates it after a change to the scene or the blob format, and
# tests/test_demo_blob.py fails while the checked-in copy is not current.
DEMO_SCENE := scenes/demo.toml
demo-blob: venv ## regenerate firmware/app/sr_demo_blob.c (the boot scene) from scenes/demo.toml
	$(SCANRAY) compile $(DEMO_SCENE) --c-array sr_demo_blob -o firmware/app/sr_demo_blob.c
.PHONY: demo-blob

# libFuzzer target on the link decoder and the command loop (fuzz/fuzz_link.c),
# ASan + UBSan, with small knobs so every CAPTURE is cheap. `make test` runs
# it for FUZZ_LINK_SECONDS over fuzz/corpus_link (new finds go under build/),
# after replaying every reproducer of a fixed (or still open) bug in
# fuzz/regress_link/.
CLANG ?= clang
FUZZ_LINK_SECONDS ?= 20
FUZZ_LINK := $(BUILD)/fuzz/fuzz_link
FUZZ_LINK_KNOBS := -DSR_APP_SCENE_CAPACITY=4096 -DSR_APP_MAX_WIDTH=32 -DSR_APP_MAX_HEIGHT=32
FUZZ_LINK_NEW := $(BUILD)/fuzz/corpus_link_new

# (This file is read before firmware/core/module.mk and sim/module.mk, so
# the prerequisites name their files directly.)
FUZZ_LINK_DEPS := fuzz/fuzz_link.c $(wildcard firmware/core/*.c firmware/core/*.h) \
                  $(APP_SRC) firmware/app/sr_app.h
$(FUZZ_LINK): $(FUZZ_LINK_DEPS)
	@mkdir -p $(dir $@)
	$(CLANG) -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
	  $(FUZZ_LINK_KNOBS) -Ifirmware/core $(APP_INC) -o $@ $(filter %.c,$^)

fuzz-link: ## fuzz the link decoder and device command loop for FUZZ_LINK_SECONDS (skips without clang unless SCANRAY_REQUIRE_ALL=1)
	@if ! command -v $(CLANG) >/dev/null; then \
	  if [ -n "$$SCANRAY_REQUIRE_ALL" ] && [ "$$SCANRAY_REQUIRE_ALL" != 0 ]; then echo "fuzz-link: FAIL: $(CLANG) not found"; exit 1; fi; \
	  echo "fuzz-link: SKIP: $(CLANG) not found"; exit 0; fi; \
	$(MAKE) --no-print-directory $(FUZZ_LINK) && mkdir -p $(FUZZ_LINK_NEW) && \
	if ! $(FUZZ_LINK) fuzz/regress_link/* > $(BUILD)/fuzz/fuzz_link_regress.log 2>&1; then \
	  echo "fuzz-link: FAIL: a saved reproducer in fuzz/regress_link/ still fails:"; \
	  grep -E "runtime error|ERROR|SUMMARY|Running" $(BUILD)/fuzz/fuzz_link_regress.log | head -20; exit 1; fi; \
	$(FUZZ_LINK) -artifact_prefix=$(BUILD)/fuzz/ -max_total_time=$(FUZZ_LINK_SECONDS) -max_len=4096 -timeout=10 \
	  -print_final_stats=1 $(FUZZ_LINK_NEW) fuzz/corpus_link > $(BUILD)/fuzz/fuzz_link.log 2>&1; \
	  st=$$?; grep -E "^(stat::number_of_executed_units|stat::new_units_added)|ERROR|SUMMARY|runtime error" $(BUILD)/fuzz/fuzz_link.log; \
	  if [ $$st -ne 0 ]; then echo "fuzz-link: FAIL (see $(BUILD)/fuzz/fuzz_link.log)"; tail -40 $(BUILD)/fuzz/fuzz_link.log; exit 1; fi; \
	  echo "fuzz-link: ok"

TEST_TARGETS += fuzz-link
.PHONY: fuzz-link

bench-link: $(SIM) ## link efficiency (payload/wire), fps and per-row overhead of 240x240 captures over a pty and TCP
	$(VPY) tests/bench_link.py

BENCH_TARGETS += bench-link
.PHONY: bench-link

# The app's knobs: rebuild tests/c/test_link_app.c with other SR_APP_* values
# and check that HELLO reports exactly those (each knob's spelling is the one
# the code reads, STYLE.md 7).
APP_KNOBS_BIN := $(BUILD)/tests/test_link_app_knobs
APP_KNOBS := -DSR_APP_SCENE_CAPACITY=2000 -DEXPECT_CAPACITY=2000 \
             -DSR_APP_MAX_WIDTH=48 -DEXPECT_MAX_WIDTH=48 \
             -DSR_APP_MAX_PAYLOAD=128 -DEXPECT_MAX_PAYLOAD=128 \
             -DSR_APP_MAX_HEIGHT=100 -DEXPECT_MAX_HEIGHT=100 -DSR_APP_READ_CHUNK=5
$(APP_KNOBS_BIN): tests/c/test_link_app.c $(APP_SRC) firmware/app/sr_app.h $(wildcard firmware/core/*.c firmware/core/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(WERROR) -Wno-missing-prototypes $(CFLAGS) -fsanitize=address,undefined \
	  -fno-sanitize-recover=all $(APP_KNOBS) -Ifirmware/core $(APP_INC) -Itests/c -o $@ \
	  tests/c/test_link_app.c $(APP_SRC) $(wildcard firmware/core/*.c) tests/c/sr_test_support.c -lm

test-app-knobs: $(APP_KNOBS_BIN) ## the app's SR_APP_* knobs reach the code (HELLO reports them)
	$(APP_KNOBS_BIN)

TEST_TARGETS += test-app-knobs
.PHONY: test-app-knobs
