# smc: shape-memory composite actuator simulator.  GNU Make, C11.
PREFIX  ?= /usr/local
CC      ?= cc
VERSION := $(shell sed -n 's/^#define SMC_VERSION "\(.*\)"/\1/p' include/smc/version.h)

# Flags of a library from its pkg-config file, or the fallback where the
# package ships none.  Evaluated once (:=), not per compile.
pkg = $(shell pkg-config $(1) $(2) 2>/dev/null || echo '$(3)')
# KLU's header (klu.h, included by SUNDIALS' sunlinsol_klu.h): SuiteSparse 7
# ships KLU.pc; Debian 12's SuiteSparse 5.12 ships no .pc file at all, so the
# fallback is its install folder.  Debian 12's SUNDIALS 6.4 ships none either
# (its headers and libraries are in the default paths).
KLU_CFLAGS  := $(call pkg,--cflags,KLU,-I/usr/include/suitesparse)
GSL_CFLAGS  := $(call pkg,--cflags,gsl,)
GSL_LIBS    := $(call pkg,--libs,gsl,-lgsl -lgslcblas -lm)
INIH_CFLAGS := $(call pkg,--cflags,inih,)
INIH_LIBS   := $(call pkg,--libs,inih,-linih)
CRITERION_LIBS := $(call pkg,--libs,criterion,-lcriterion)

CPPFLAGS += -Iinclude -Isrc $(KLU_CFLAGS) $(GSL_CFLAGS) $(INIH_CFLAGS) -D_POSIX_C_SOURCE=200809L
CFLAGS   ?= -O2 -g
# Required flags live apart from CFLAGS so `make CFLAGS=...` (check-mem) keeps them.
# -fvisibility=hidden: libsmc.so exports only the public headers' declarations
# (SMC_VISIBLE_BEGIN/END in include/smc/common.h).
SMC_CFLAGS := -std=c11 -Wall -Wextra -Werror -fPIC -fvisibility=hidden
LDLIBS   += -lsundials_idas -lsundials_nvecserial -lsundials_sunlinsolklu \
            -lsundials_sunmatrixsparse -lklu $(GSL_LIBS) $(INIH_LIBS) -lpthread -lm

BUILD   ?= build
# The library's layers, lowest first; a file includes only headers of its own
# layer or below (scripts/check-layers.sh, part of make test).
LAYERS  := util engine studies api
LIB_SRC := $(sort $(foreach l,$(LAYERS),$(wildcard src/$(l)/*.c)))
CLI_SRC := $(sort $(wildcard src/cli/*.c))
TST_SRC := $(sort $(wildcard tests/test_*.c))
EXAMPLES := $(patsubst examples/%.c,$(BUILD)/%,$(wildcard examples/*.c))
LIB_OBJ := $(LIB_SRC:%.c=$(BUILD)/%.o)
CLI_OBJ := $(CLI_SRC:%.c=$(BUILD)/%.o)
TST_OBJ := $(TST_SRC:%.c=$(BUILD)/%.o)

.PHONY: all deps run test mutants bench compare-builds blind blind-dev blind-cross blind-same examples docs plots check-mem install clean
all: $(BUILD)/libsmc.a $(BUILD)/libsmc.so $(BUILD)/smc

deps:
	@sh scripts/deps.sh

# Each object depends on the headers it includes (-MMD -MP: build/*.d).
$(BUILD)/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(SMC_CFLAGS) $(CFLAGS) -MMD -MP -c $< -o $@

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)

# The vector kernels stand in for Debian's unoptimised SUNDIALS loops
# (src/engine/kernels.c): vectorised, with the runtime alias check -O2 leaves out,
# and never contracted into FMAs (clang's default), which would break their
# bit-identity with the stock loops.  Apart from CFLAGS, which make CFLAGS=...
# replaces.
SMC_KERNEL_FLAGS := -ftree-vectorize -fvect-cost-model=dynamic -ffp-contract=off
$(BUILD)/src/engine/kernels.o: SMC_CFLAGS += $(SMC_KERNEL_FLAGS)

$(BUILD)/libsmc.a: $(LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(BUILD)/libsmc.so: $(LIB_OBJ)
	$(CC) -shared $(LDFLAGS) -Wl,-soname,libsmc.so.0 -o $@ $^ $(LDLIBS)

$(BUILD)/smc: $(CLI_OBJ) $(BUILD)/libsmc.a
	$(CC) $(LDFLAGS) -o $@ $(CLI_OBJ) $(BUILD)/libsmc.a $(LDLIBS)

$(BUILD)/test_%: $(BUILD)/tests/test_%.o $(BUILD)/libsmc.a
	$(CC) $(LDFLAGS) -o $@ $< $(BUILD)/libsmc.a $(CRITERION_LIBS) $(LDLIBS)

TEST_BINS := $(TST_SRC:tests/%.c=$(BUILD)/%)

# Tests run with the repo root as working directory; SMC_BIN lets CLI tests find the program.
test: deps all $(TEST_BINS) $(EXAMPLES)
	@sh scripts/check-layers.sh
	@set -e; for t in $(TEST_BINS); do echo "== $$t"; SMC_BIN=$(BUILD)/smc $$t --jobs 2; done

# Each scripts/mutants/*.patch breaks one piece of physics and names the test
# that must then fail; applied one at a time to a temporary copy of the tree.
mutants: deps all
	@BUILD=$(BUILD) sh scripts/mutants.sh

run: deps all
	$(BUILD)/smc run configs/paper.ini --out out/paper

# smc-mpi: the sweep over MPI ranks (Open MPI's mpicc); not part of `all`.
MPICC   ?= mpicc
MPI_SRC := $(sort $(wildcard src/mpi/*.c))
.PHONY: mpi
mpi: $(BUILD)/smc-mpi

$(BUILD)/smc-mpi: $(MPI_SRC) $(BUILD)/libsmc.a $(wildcard include/smc/*.h src/*/*.h)
	$(MPICC) $(CPPFLAGS) $(SMC_CFLAGS) $(CFLAGS) $(LDFLAGS) -o $@ $(MPI_SRC) $(BUILD)/libsmc.a $(LDLIBS)

$(BUILD)/bench_%: $(BUILD)/bench/bench_%.o $(BUILD)/libsmc.a
	$(CC) $(LDFLAGS) -o $@ $< $(BUILD)/libsmc.a $(LDLIBS)

# Every output of the working tree byte for byte against a reference commit
# (issue 20: a refactor leaves behaviour unchanged; COMPARE_REF=..., default
# 55f82dc; timing and version fields masked; about 3 minutes).
compare-builds:
	sh scripts/compare-builds.sh

bench: deps all $(BUILD)/bench_cycle $(BUILD)/bench_diagnose $(BUILD)/bench_gradient $(BUILD)/bench_sens_cost
	$(BUILD)/bench_cycle configs/paper.ini
	$(BUILD)/bench_gradient
	sh scripts/bench-ir.sh $(BUILD)/bench_gradient
	$(BUILD)/bench_diagnose
	$(BUILD)/bench_sens_cost $(wildcard ../shared/data/blind-dev/nominal.ini)
	sh scripts/bench-compare.sh

# API reference from the headers' doc comments (doxygen is optional).
docs:
	@if command -v doxygen >/dev/null; then doxygen Doxyfile && echo "build/docs/html/index.html"; \
	else echo "make docs: doxygen is not installed (apt-get install doxygen); the API is documented in include/smc/api.h"; fi

# Examples of the embedding API (examples/*.c), built against the library;
# tests/test_examples.c runs each that has an expected output (examples/*.out).
examples: $(EXAMPLES)
$(EXAMPLES): $(BUILD)/%: $(BUILD)/examples/%.o $(BUILD)/libsmc.a
	$(CC) $(LDFLAGS) -o $@ $< $(BUILD)/libsmc.a $(LDLIBS)
$(BUILD)/test_examples: $(EXAMPLES)

# The gap diagnosis on data it did not make: the development set and the
# cross-model suite, one after the other (exit 1 when either fails).
blind: deps all
	@rc=0; SMC=$(BUILD)/smc sh scripts/blind-dev.sh ../shared/data/blind-dev out/blind-dev || rc=1; \
	SMC=$(BUILD)/smc sh scripts/blind-cross.sh out/blind-cross || rc=1; exit $$rc

# The 12 runs of an independent simulator (../shared/data/blind-dev) scored
# by ../shared/tools/score-blind.py (about 29 minutes).
blind-dev: deps all
	SMC=$(BUILD)/smc sh scripts/blind-dev.sh ../shared/data/blind-dev out/blind-dev

# The cross-model suite (scripts/blind-cross.py: 43 cases made by smc synth
# from a truth that differs from the nominal as a real strip does) and its
# confusion table (docs/diagnosis.md, "The cross-model suite").
blind-cross: deps all
	SMC=$(BUILD)/smc sh scripts/blind-cross.sh out/blind-cross

# The same-model suite (cases smc synthesised itself: a consistency check of
# the inverse problem, kept as a regression test): 24 seeded cases
# (BLIND_CASES=N for more).
BLIND_CASES ?= 24
$(BUILD)/blind: $(BUILD)/bench/blind_main.o $(BUILD)/tests/support/blind.o $(BUILD)/libsmc.a
	$(CC) $(LDFLAGS) -o $@ $(BUILD)/bench/blind_main.o $(BUILD)/tests/support/blind.o $(BUILD)/libsmc.a $(LDLIBS)

blind-same: deps all $(BUILD)/blind
	$(BUILD)/blind $(BLIND_CASES) out/blind

# The diagnosis tests run a small blind set (tests/support/blind.c).
$(BUILD)/test_diagnose: $(BUILD)/tests/test_diagnose.o $(BUILD)/tests/support/blind.o $(BUILD)/libsmc.a
	$(CC) $(LDFLAGS) -o $@ $< $(BUILD)/tests/support/blind.o $(BUILD)/libsmc.a $(CRITERION_LIBS) $(LDLIBS)

plots: run
	@sh plots/make-plots.sh out/paper

# Whole test suite under ASan + UBSan in a separate build tree, then the
# threaded parts under ThreadSanitizer (check-tsan, mk/hardening.mk).
check-mem: deps
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 $(MAKE) BUILD=build-asan CFLAGS="-O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined" \
	        LDFLAGS="-fsanitize=address,undefined" test
	$(MAKE) check-tsan

# The installed smc links libsmc.a (no run-time search path needed); hosts
# that link libsmc.so get PREFIX/lib as their rpath from smc.pc.  The plot
# scripts, configs and examples go under PREFIX/share/smc, where the
# installed smc finds its plots (relative to itself: PREFIX/bin/../share).
SHARE := $(DESTDIR)$(PREFIX)/share/smc
install: all
	install -d $(DESTDIR)$(PREFIX)/lib $(DESTDIR)$(PREFIX)/include/smc $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/lib/pkgconfig
	install -d $(SHARE)/plots $(SHARE)/configs $(SHARE)/examples
	install -m 644 $(BUILD)/libsmc.a $(DESTDIR)$(PREFIX)/lib/
	install -m 755 $(BUILD)/libsmc.so $(DESTDIR)$(PREFIX)/lib/libsmc.so.0
	ln -sf libsmc.so.0 $(DESTDIR)$(PREFIX)/lib/libsmc.so
	install -m 644 include/smc/*.h $(DESTDIR)$(PREFIX)/include/smc/
	install -m 755 $(BUILD)/smc $(DESTDIR)$(PREFIX)/bin/
	install -m 644 plots/*.gp plots/*.gpi $(SHARE)/plots/
	install -m 755 plots/make-plots.sh $(SHARE)/plots/
	install -m 644 configs/*.ini configs/README.md $(SHARE)/configs/
	install -m 644 examples/*.c examples/*.out examples/*.py $(SHARE)/examples/
	sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@VERSION@|$(VERSION)|g' smc.pc.in > $(DESTDIR)$(PREFIX)/lib/pkgconfig/smc.pc

clean:
	rm -rf build build-asan out
include mk/fuzz.mk
include mk/hardening.mk
