# fuzz: the libFuzzer targets (ASan + UBSan) and the runs `make test` makes
# of them: the scene loader (fuzz_scene.c), the link decoder with the
# device command loop (fuzz_link.c), and both built with the simulator's
# limits. Saved reproducers of fixed bugs live in regress_*/, seed corpora
# in corpus_*/ (or under $(BUILD)/fuzz when generated). Read after
# firmware/*/module.mk, so the core and app source lists are known.
CLANG ?= clang

# libFuzzer target on the scene loader (and the renderer on what it
# accepts), ASan + UBSan; `make test` runs it for FUZZ_SECONDS over a corpus
# seeded with every compiled scene in scenes/ and the small mesh scenes of
# fuzz/make_corpus_scene.py (valid MESH and MESHDATA sections), after
# replaying the reproducers in fuzz/regress_scene/. Inputs may be as long
# as FUZZ_SCENE_MAX_LEN: scenes/mesh.toml's blob (the knot, about 68 KiB)
# is a seed, whole (fuzz_scene.c's buffer holds 128 KiB).
FUZZ_SECONDS ?= 30
FUZZ_SCENE_MAX_LEN ?= 131072
FUZZ_FLAGS = -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all $(CORE_INC)
FUZZ_SCENE := $(BUILD)/fuzz/fuzz_scene
FUZZ_SCENE_CORPUS := $(BUILD)/fuzz/corpus_scene

$(FUZZ_SCENE): fuzz/fuzz_scene.c $(CORE_SRC)
	@mkdir -p $(dir $@)
	$(CLANG) $(FUZZ_FLAGS) -o $@ $^

fuzz-scene: ## fuzz the scene loader for FUZZ_SECONDS (skips without clang unless SCANRAY_REQUIRE_ALL=1)
	@if ! command -v $(CLANG) >/dev/null; then \
	  if [ -n "$$SCANRAY_REQUIRE_ALL" ] && [ "$$SCANRAY_REQUIRE_ALL" != 0 ]; then echo "fuzz-scene: FAIL: $(CLANG) not found"; exit 1; fi; \
	  echo "fuzz-scene: SKIP: $(CLANG) not found"; exit 0; fi; \
	$(MAKE) --no-print-directory $(FUZZ_SCENE) && mkdir -p $(FUZZ_SCENE_CORPUS) && \
	for s in scenes/*.toml; do $(SCANRAY) compile $$s -o $(FUZZ_SCENE_CORPUS)/$$(basename $$s .toml).srb >/dev/null || exit 1; done && \
	$(VPY) fuzz/make_corpus_scene.py $(FUZZ_SCENE_CORPUS) >/dev/null && \
	if ! $(FUZZ_SCENE) fuzz/regress_scene/* > $(BUILD)/fuzz/fuzz_scene_regress.log 2>&1; then \
	  echo "fuzz-scene: FAIL: a saved reproducer in fuzz/regress_scene/ still fails:"; \
	  grep -E "runtime error|ERROR|SUMMARY|Running" $(BUILD)/fuzz/fuzz_scene_regress.log | head -20; exit 1; fi; \
	$(FUZZ_SCENE) -max_total_time=$(FUZZ_SECONDS) -max_len=$(FUZZ_SCENE_MAX_LEN) -artifact_prefix=$(BUILD)/fuzz/ \
	  -print_final_stats=1 $(FUZZ_SCENE_CORPUS) 2>&1 | \
	  grep -E "^(stat::number_of_executed_units|stat::new_units_added|==.*ERROR|SUMMARY)|runtime error|Done" ; \
	  test $${PIPESTATUS[0]} -eq 0

TEST_TARGETS += fuzz-scene
.PHONY: fuzz-scene

# libFuzzer target on the link decoder and the command loop (fuzz/fuzz_link.c),
# ASan + UBSan, with small knobs so every CAPTURE is cheap. `make test` runs
# it for FUZZ_LINK_SECONDS over fuzz/corpus_link (new finds go under build/),
# after replaying every reproducer of a fixed (or still open) bug in
# fuzz/regress_link/.
FUZZ_LINK_SECONDS ?= 20
FUZZ_LINK := $(BUILD)/fuzz/fuzz_link
FUZZ_LINK_KNOBS := -DSR_APP_SCENE_CAPACITY=4096 -DSR_APP_MAX_WIDTH=32 -DSR_APP_MAX_HEIGHT=32
FUZZ_LINK_NEW := $(BUILD)/fuzz/corpus_link_new

FUZZ_LINK_DEPS := fuzz/fuzz_link.c $(CORE_SRC) $(wildcard firmware/core/*.h) \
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

# Both fuzz targets built once with the simulator's configuration (its
# larger limits change array sizes and the saturating shading path):
# `fuzz-simcfg` builds them, replays the saved reproducers
# (fuzz/regress_scene/) and runs each for 20000 inputs from a fixed seed
# (the same inputs on every machine), the scene fuzzer over the same corpus
# as fuzz-scene (meshes included).
FUZZ_SIMCFG_FLAGS = -DSR_CONFIG='"sim_config.h"' -Isim
fuzz-simcfg: ## build both fuzzers with the simulator's limits, replay fuzz/regress_scene, run each for 20000 seeded inputs (skips without clang unless SCANRAY_REQUIRE_ALL=1)
	@if ! command -v $(CLANG) >/dev/null; then \
	  if [ -n "$$SCANRAY_REQUIRE_ALL" ] && [ "$$SCANRAY_REQUIRE_ALL" != 0 ]; then echo "fuzz-simcfg: FAIL: $(CLANG) not found"; exit 1; fi; \
	  echo "fuzz-simcfg: SKIP: $(CLANG) not found"; exit 0; fi; \
	mkdir -p $(BUILD)/fuzz $(FUZZ_SCENE_CORPUS) && \
	$(CLANG) $(FUZZ_FLAGS) $(FUZZ_SIMCFG_FLAGS) -o $(BUILD)/fuzz/fuzz_scene_simcfg fuzz/fuzz_scene.c $(CORE_SRC) && \
	$(CLANG) -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all $(FUZZ_SIMCFG_FLAGS) \
	  $(FUZZ_LINK_KNOBS) -Ifirmware/core $(APP_INC) -o $(BUILD)/fuzz/fuzz_link_simcfg fuzz/fuzz_link.c \
	  $(CORE_SRC) $(APP_SRC) && \
	for s in scenes/*.toml; do $(SCANRAY) compile $$s -o $(FUZZ_SCENE_CORPUS)/$$(basename $$s .toml).srb >/dev/null || exit 1; done && \
	$(VPY) fuzz/make_corpus_scene.py $(FUZZ_SCENE_CORPUS) >/dev/null && \
	$(BUILD)/fuzz/fuzz_scene_simcfg fuzz/regress_scene/* > $(BUILD)/fuzz/fuzz_scene_simcfg.log 2>&1 && \
	$(BUILD)/fuzz/fuzz_scene_simcfg -seed=1 -runs=20000 -max_len=$(FUZZ_SCENE_MAX_LEN) -artifact_prefix=$(BUILD)/fuzz/ \
	  $(FUZZ_SCENE_CORPUS) >> $(BUILD)/fuzz/fuzz_scene_simcfg.log 2>&1 && \
	mkdir -p $(BUILD)/fuzz/corpus_link_simcfg && \
	$(BUILD)/fuzz/fuzz_link_simcfg -seed=1 -runs=20000 -max_len=4096 -timeout=10 -artifact_prefix=$(BUILD)/fuzz/ \
	  $(BUILD)/fuzz/corpus_link_simcfg \
	  fuzz/corpus_link > $(BUILD)/fuzz/fuzz_link_simcfg.log 2>&1 \
	  && echo "fuzz-simcfg: ok" || { echo "fuzz-simcfg: FAIL (see $(BUILD)/fuzz/fuzz_*_simcfg.log)"; tail -30 $(BUILD)/fuzz/fuzz_*_simcfg.log; exit 1; }

TEST_TARGETS += fuzz-simcfg
.PHONY: fuzz-simcfg
