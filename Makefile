# Makefile — PaNDaS in C.  One hand-written Makefile (see README "Building").
#
#   make            library build/libpandas.a and command build/pandas
#   make test       build and run the test suite (float build + double gradient-check build)
#   make asan       the same suite under AddressSanitizer + UndefinedBehaviorSanitizer
#   make bench      benchmarks, with the PyTorch reference measured in the same run
#   make demo       the main job on the embedded synthetic data
#   make fuzz       every libFuzzer harness fuzz/fuzz_*.c for FUZZ_SECONDS each (clang; build/fuzz)
#   make fuzz-ci    the same, briefly (FUZZ_CI_SECONDS each), as .ci/run does
#   make fuzz-corpus  regenerate the committed seeds fuzz/corpus/ (fuzz/make_corpus.c)
#   make valgrind   a representative part of the suite under valgrind (docs/reliability.md)
#   make clean
#
# BUILD=dir puts every output under dir (default build/); tests/benches can run from parallel
# trees.  WERROR=1 turns warnings into errors (CI).  Missing Debian packages are installed first
# by tools/setup-deps.sh (only when missing).

BUILD   ?= build
CC      ?= cc
OPT     ?= -O2
MARCH   ?= -march=native
MULTIARCH := $(shell $(CC) -print-multiarch 2>/dev/null || echo x86_64-linux-gnu)

WARN    = -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes -Wno-unused-parameter
ifeq ($(WERROR),1)
WARN   += -Werror
endif
CPPFLAGS = -Iinclude -Isrc -Itests -I/usr/include/suitesparse -I/usr/include/hdf5/serial \
           -D_XOPEN_SOURCE=700 -MMD -MP
CFLAGS  = -std=c11 $(OPT) -g $(MARCH) -fopenmp $(WARN) $(SAN)
LDFLAGS = -fopenmp $(SAN) -L/usr/lib/$(MULTIARCH)/hdf5/serial
LDLIBS  = -lcholmod -lamd -lcolamd -lcamd -lccolamd -lsuitesparseconfig -larpack -llapacke \
          -llapack -lopenblas -lpng -lcjson -lhdf5 -lz -lm

LIB_SRC  := $(sort $(filter-out src/cli/%,$(wildcard src/*/*.c)))
CLI_SRC  := $(sort $(wildcard src/cli/*.c))
TEST_SRC := $(sort $(wildcard tests/*.c))
BENCH_SRC:= $(sort $(wildcard bench/*.c))

LIB_OBJ   := $(LIB_SRC:%.c=$(BUILD)/obj/%.o)
LIB64_OBJ := $(LIB_SRC:%.c=$(BUILD)/obj64/%.o)
CLI_OBJ   := $(CLI_SRC:%.c=$(BUILD)/obj/%.o)
TEST_OBJ  := $(TEST_SRC:%.c=$(BUILD)/obj/%.o)
TEST64_OBJ:= $(TEST_SRC:%.c=$(BUILD)/obj64/%.o)
BENCH_OBJ := $(BENCH_SRC:%.c=$(BUILD)/obj/%.o)

DEPS_STAMP := $(BUILD)/.deps-ok

.PHONY: all test asan bench demo clean deps fixtures fuzz fuzz-ci fuzz-build fuzz-corpus valgrind
all: $(BUILD)/pandas $(BUILD)/libpandas.a

deps: $(DEPS_STAMP)
$(DEPS_STAMP): tools/setup-deps.sh
	@mkdir -p $(BUILD)
	@sh tools/setup-deps.sh build
	@touch $@

$(BUILD)/obj/%.o: %.c | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/obj64/%.o: %.c | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -DPN_REAL_DOUBLE $(CFLAGS) -c $< -o $@

$(BUILD)/libpandas.a: $(LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(BUILD)/libpandas64.a: $(LIB64_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(BUILD)/pandas: $(CLI_OBJ) $(BUILD)/libpandas.a
	$(CC) $(LDFLAGS) -o $@ $(CLI_OBJ) $(BUILD)/libpandas.a $(LDLIBS)

$(BUILD)/pn_tests: $(TEST_OBJ) $(BUILD)/libpandas.a
	$(CC) $(LDFLAGS) -o $@ $(TEST_OBJ) $(BUILD)/libpandas.a $(LDLIBS)

$(BUILD)/pn_tests_f64: $(TEST64_OBJ) $(BUILD)/libpandas64.a
	$(CC) $(LDFLAGS) -o $@ $(TEST64_OBJ) $(BUILD)/libpandas64.a $(LDLIBS)

$(BUILD)/pn_bench: $(BENCH_OBJ) $(BUILD)/libpandas.a
	$(CC) $(LDFLAGS) -o $@ $(BENCH_OBJ) $(BUILD)/libpandas.a $(LDLIBS)

# The suite: float build (all tests but the gradient checks), then the double build (gradient
# checks only); tests/run.sh prints the combined "N passed, N failed" last.  T="prefix ..."
# selects tests by name prefix.
test: $(BUILD)/pn_tests $(BUILD)/pn_tests_f64 $(BUILD)/pandas
	sh tests/run.sh $(BUILD) $(T)

asan:
	ASAN_OPTIONS=$${ASAN_OPTIONS:-detect_leaks=1} $(MAKE) BUILD=build/asan OPT=-O1 \
	    SAN="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" \
	    test

bench: $(BUILD)/pn_bench $(BUILD)/pandas
	@sh tools/setup-deps.sh bench
	sh bench/run.sh $(BUILD)

demo: $(BUILD)/pandas
	sh tools/demo.sh $(BUILD)

fixtures:
	@sh tools/setup-deps.sh fixtures
	/usr/bin/python3 tools/make_reference.py tests/data
	/usr/bin/python3 tools/make_model_reference.py tests/data

# ---- fuzzing (docs/reliability.md) ----------------------------------------------------------
# Every fuzz/fuzz_<name>.c defines LLVMFuzzerTestOneInput; its seed corpus is fuzz/corpus/<name>/.
# The library is compiled again with clang, coverage and ASan+UBSan, and -DPN_FUZZING (which
# turns on the allocation limit of src/core/alloc.c; never in the product build).
FUZZ_BUILD   ?= $(BUILD)/fuzz
FUZZ_CC      ?= clang
FUZZ_SECONDS ?= 60
FUZZ_CI_SECONDS ?= 8
FUZZ_SRC  := $(sort $(wildcard fuzz/fuzz_*.c))
FUZZ_BIN  := $(FUZZ_SRC:fuzz/%.c=$(FUZZ_BUILD)/%)
FUZZ_LIB_OBJ := $(LIB_SRC:%.c=$(FUZZ_BUILD)/obj/%.o)
FUZZ_SAN  = -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
FUZZ_CFLAGS = -std=c11 -O1 -g -fopenmp $(WARN) -Wno-unknown-pragmas -Wno-pass-failed $(FUZZ_SAN) -DPN_FUZZING
FUZZ_STAMP := $(FUZZ_BUILD)/.deps-ok

$(FUZZ_STAMP): tools/setup-deps.sh
	@mkdir -p $(FUZZ_BUILD)
	@sh tools/setup-deps.sh fuzz
	@touch $@

$(FUZZ_BUILD)/obj/%.o: %.c | $(FUZZ_STAMP)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(CPPFLAGS) $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link -c $< -o $@

$(FUZZ_BUILD)/libpandas.a: $(FUZZ_LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(FUZZ_BUILD)/fuzz_%: fuzz/fuzz_%.c $(wildcard fuzz/*.h) $(FUZZ_BUILD)/libpandas.a
	$(FUZZ_CC) $(CPPFLAGS) -Ifuzz $(FUZZ_CFLAGS) -fsanitize=fuzzer -o $@ $< \
	    $(FUZZ_BUILD)/libpandas.a -L/usr/lib/$(MULTIARCH)/hdf5/serial $(LDLIBS)

fuzz-build: $(FUZZ_BIN)

# Regenerates the committed seeds (fuzz/make_corpus.c, ordinary build).
fuzz-corpus: $(BUILD)/libpandas.a
	$(CC) $(CPPFLAGS) -Ifuzz $(CFLAGS) -o $(BUILD)/make_corpus fuzz/make_corpus.c $(BUILD)/libpandas.a \
	    $(LDFLAGS) $(LDLIBS)
	rm -rf fuzz/corpus && $(BUILD)/make_corpus fuzz/corpus

# Fails on a crash, a leak, a hang (> 1 s on one input), an allocation over the limit or RSS
# over FUZZ_RSS_MB.  New inputs go to $(FUZZ_BUILD)/corpus/<name>/ (the committed seeds are read).
fuzz: $(FUZZ_BIN)
	sh fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS) $(FUZZ_BIN)

fuzz-ci: $(FUZZ_BIN)
	sh fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_CI_SECONDS) $(FUZZ_BIN)

# ---- valgrind (docs/reliability.md) ----------------------------------------------------------
# A representative part of the suite (the file readers and writers, the atomic-file layer under
# injected faults, masks, images, the operator bundle, checkpoints, one training and its resume)
# under valgrind memcheck, in its own build without -march=native (valgrind does not know
# AVX-512).  Children (the `pandas` command the CLI tests run) are traced too.
VALGRIND_TESTS ?= core/ mesh/ data/npy data/manifest fault/ ckpt/ edit_mask/ render/png \
                  render/gif_roundtrip geom/operators_cache linalg/ train/resume_is_exact
valgrind:
	@sh tools/setup-deps.sh valgrind
	$(MAKE) BUILD=build/valgrind MARCH= OPT=-O1 build/valgrind/pn_tests build/valgrind/pandas
	sh tools/valgrind.sh build/valgrind $(VALGRIND_TESTS)

clean:
	rm -rf build

-include $(wildcard $(LIB_OBJ:.o=.d) $(LIB64_OBJ:.o=.d) $(CLI_OBJ:.o=.d) $(TEST_OBJ:.o=.d) \
             $(TEST64_OBJ:.o=.d) $(BENCH_OBJ:.o=.d) $(FUZZ_LIB_OBJ:.o=.d))
