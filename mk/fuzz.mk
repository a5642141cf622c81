# The libFuzzer harnesses of tests/fuzz/ (included at the end of the
# Makefile; the ThreadSanitizer part of check-mem is in mk/hardening.mk).
#
#   make fuzz [FUZZ_SECONDS=60]   build build-fuzz/ and run every harness N s
#   make fuzz-smoke               the same, 10 s per harness (.ci/run)
#   make -j2 fuzz ...             two harnesses at a time
#
# The library is built with clang -fsanitize=fuzzer-no-link,address,undefined
# into build-fuzz/, each harness with -fsanitize=fuzzer,address,undefined.
# Every harness runs on its working corpus build-fuzz/corpus/NAME (new inputs
# go there) seeded from tests/fuzz/corpus/NAME; crashes, timeouts (hangs
# longer than FUZZ_TIMEOUT s), leaks and out-of-memory inputs land in
# build-fuzz/artifacts/ and make the target fail (the artifacts of the
# previous run move to build-fuzz/artifacts-previous/).  Logs with libFuzzer's final
# statistics (executions, exec/s) are in build-fuzz/logs/NAME.log.

FUZZ_SECONDS ?= 60
FUZZ_TIMEOUT ?= 10
FUZZ_RSS_MB  ?= 2048
FUZZ_CC      ?= clang
FUZZ_DIR     := build-fuzz
FUZZ_NAMES   := config set sweep measured instrument
FUZZ_SAN     := address,undefined
FUZZ_CFLAGS  := -std=c11 -O1 -g -fno-omit-frame-pointer -Wall -Wextra -fno-sanitize-recover=undefined
FUZZ_LIB_OBJ := $(LIB_SRC:%.c=$(FUZZ_DIR)/%.o)
FUZZ_BINS    := $(FUZZ_NAMES:%=$(FUZZ_DIR)/fuzz_%)
FUZZ_RUNS    := $(FUZZ_NAMES:%=fuzz-run-%)

.PHONY: fuzz fuzz-smoke fuzz-build fuzz-clean $(FUZZ_RUNS)

# Each object depends on the headers it includes (-MMD -MP: build-fuzz/*.d).
$(FUZZ_DIR)/src/%.o: src/%.c
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(CPPFLAGS) $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link,$(FUZZ_SAN) -MMD -MP -c $< -o $@

-include $(shell find $(FUZZ_DIR) -name '*.d' 2>/dev/null)

$(FUZZ_DIR)/libsmc.a: $(FUZZ_LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(FUZZ_DIR)/fuzz_%: tests/fuzz/fuzz_%.c tests/fuzz/fuzz_common.h $(FUZZ_DIR)/libsmc.a
	$(FUZZ_CC) $(CPPFLAGS) $(FUZZ_CFLAGS) -fsanitize=fuzzer,$(FUZZ_SAN) $< $(FUZZ_DIR)/libsmc.a $(LDLIBS) -o $@

fuzz-build: fuzz-check-tools $(FUZZ_BINS)

# clang and its libFuzzer runtime are Debian packages scripts/deps.sh does not
# install (only the fuzz targets need them).
.PHONY: fuzz-check-tools
fuzz-check-tools:
	@command -v $(FUZZ_CC) >/dev/null 2>&1 && echo 'int LLVMFuzzerTestOneInput(const char *d, long n) { return 0; }' | \
	  $(FUZZ_CC) -fsanitize=fuzzer -x c - -o /dev/null 2>/dev/null || \
	  { echo "make fuzz needs clang with libFuzzer: apt-get install clang libclang-rt-14-dev"; exit 1; }

# One harness: never fails itself (so that with -j every harness runs to its
# end); the status goes to build-fuzz/logs/NAME.status for `fuzz` to check.
$(FUZZ_RUNS): fuzz-run-%: $(FUZZ_DIR)/fuzz_%
	@mkdir -p $(FUZZ_DIR)/corpus/$* $(FUZZ_DIR)/artifacts $(FUZZ_DIR)/logs
	@echo "== fuzz $* for $(FUZZ_SECONDS) s (log: $(FUZZ_DIR)/logs/$*.log)"
	@ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  $(FUZZ_DIR)/fuzz_$* -max_total_time=$(FUZZ_SECONDS) -timeout=$(FUZZ_TIMEOUT) \
	  -rss_limit_mb=$(FUZZ_RSS_MB) -malloc_limit_mb=$(FUZZ_RSS_MB) -print_final_stats=1 \
	  -artifact_prefix=$(FUZZ_DIR)/artifacts/$*- \
	  $(FUZZ_DIR)/corpus/$* tests/fuzz/corpus/$* > $(FUZZ_DIR)/logs/$*.log 2>&1; \
	  echo $$? > $(FUZZ_DIR)/logs/$*.status; \
	  grep -E '^stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb)' \
	    $(FUZZ_DIR)/logs/$*.log | sed 's/^/   $* /' || true

fuzz: fuzz-build
	@rm -rf $(FUZZ_DIR)/artifacts-previous $(FUZZ_DIR)/logs/*.status
	@if [ -d $(FUZZ_DIR)/artifacts ]; then mv $(FUZZ_DIR)/artifacts $(FUZZ_DIR)/artifacts-previous; fi
	@$(MAKE) --no-print-directory $(FUZZ_RUNS)
	@fail=0; for n in $(FUZZ_NAMES); do \
	  st=$$(cat $(FUZZ_DIR)/logs/$$n.status 2>/dev/null || echo missing); \
	  if [ "$$st" != 0 ]; then echo "fuzz $$n: FAILED (status $$st), see $(FUZZ_DIR)/logs/$$n.log"; fail=1; fi; \
	done; \
	arts=$$(ls $(FUZZ_DIR)/artifacts 2>/dev/null); \
	if [ -n "$$arts" ]; then echo "fuzz artifacts in $(FUZZ_DIR)/artifacts:"; echo "$$arts" | sed 's/^/  /'; fail=1; fi; \
	if [ $$fail = 0 ]; then echo "fuzz: $(FUZZ_NAMES): no crash, hang or leak in $(FUZZ_SECONDS) s each"; fi; \
	exit $$fail

fuzz-smoke:
	@$(MAKE) --no-print-directory fuzz FUZZ_SECONDS=10

fuzz-clean:
	rm -rf $(FUZZ_DIR)

# make clean also removes the fuzz tree.
clean: fuzz-clean
