# ThreadSanitizer (make check-tsan; the end of make check-mem), included at
# the end of the Makefile after mk/fuzz.mk.
#
# The embedding API's threads run in a plain program, tests/tsan/api_threads.c
# (8 actuators in 8 threads against serial runs, a gradient on 2 threads).
$(BUILD)/api_threads: $(BUILD)/tests/tsan/api_threads.o $(BUILD)/libsmc.a
	$(CC) $(LDFLAGS) -o $@ $< $(BUILD)/libsmc.a $(LDLIBS)
#
# build-tsan/smc is built with gcc -fsanitize=thread; the tests that drive
# threads through the program run with SMC_BIN=build-tsan/smc: every sweep
# test (thread pool, journal, resume after kill -9), the failing-points sweep
# on 2 threads, the threads suite (sweep and diagnose, 1 vs 2 threads) and the
# diagnose command (candidates on all CPUs).  The Criterion test binaries
# themselves stay uninstrumented: Criterion's runner does not start under
# TSan (Snaipe/Criterion#274).  Reports go to build-tsan/tsan.PID and a
# racing smc exits 66; either fails the target.
TSAN_DIR  := build-tsan
TSAN_RUNS := "test_sweep" "test_threads" "test_forced --filter forced/failing_points*" \
             "test_diagnose --filter diagnose/command*"
.PHONY: check-tsan
check-tsan:
	$(MAKE) BUILD=$(TSAN_DIR) CFLAGS="-O1 -g -fno-omit-frame-pointer -fsanitize=thread" LDFLAGS="-fsanitize=thread" \
	        $(TSAN_DIR)/smc
	$(MAKE) $(BUILD)/test_sweep $(BUILD)/test_threads $(BUILD)/test_forced $(BUILD)/test_diagnose
	$(MAKE) BUILD=$(TSAN_DIR) CFLAGS="-O1 -g -fno-omit-frame-pointer -fsanitize=thread" LDFLAGS="-fsanitize=thread" \
	        $(TSAN_DIR)/api_threads
	@rm -f $(TSAN_DIR)/tsan.*; set -ef; export TSAN_OPTIONS="exitcode=66 log_path=$(CURDIR)/$(TSAN_DIR)/tsan"; \
	echo "== tsan: $(TSAN_DIR)/api_threads (the embedding API in 8 threads)"; $(TSAN_DIR)/api_threads; \
	for t in $(TSAN_RUNS); do echo "== tsan: SMC_BIN=$(TSAN_DIR)/smc $(BUILD)/$$t"; \
	  SMC_BIN=$(TSAN_DIR)/smc $(BUILD)/$$t --jobs 1; done; \
	set +f; if ls $(TSAN_DIR)/tsan.* >/dev/null 2>&1; then echo "ThreadSanitizer reports:"; cat $(TSAN_DIR)/tsan.*; exit 1; fi; \
	echo "tsan: no data race reported"

# make clean also removes check-mem's ThreadSanitizer tree.
.PHONY: tsan-clean
tsan-clean:
	rm -rf $(TSAN_DIR)
clean: tsan-clean
