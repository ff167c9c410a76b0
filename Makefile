# Makefile — PaNDaS in C.  One hand-written Makefile (see README "Building").
#
#   make            library build/libpandas.a and command build/pandas
#   make test       build and run the test suite (float build + double gradient-check build)
#   make asan       the same suite under AddressSanitizer + UndefinedBehaviorSanitizer
#   make bench      benchmarks, with the PyTorch reference measured in the same run
#   make demo       the main job on the embedded synthetic data
#   make models     retrain the shipped models/ from ../shared/data (tools/train-release.sh)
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

.PHONY: all test asan bench demo clean deps fixtures models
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

# `--model NAME` finds models/NAME.safetensors of this source tree (src/model/model_io.h)
$(BUILD)/obj/src/model/model_io.o $(BUILD)/obj64/src/model/model_io.o: \
    CPPFLAGS += -DPN_SOURCE_DIR='"$(CURDIR)"'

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

models: $(BUILD)/pandas
	P=$(BUILD)/pandas OUT=$(BUILD)/release sh tools/train-release.sh all

fixtures:
	@sh tools/setup-deps.sh fixtures
	/usr/bin/python3 tools/make_reference.py tests/data
	/usr/bin/python3 tools/make_model_reference.py tests/data

clean:
	rm -rf build

-include $(wildcard $(LIB_OBJ:.o=.d) $(LIB64_OBJ:.o=.d) $(CLI_OBJ:.o=.d) $(TEST_OBJ:.o=.d) \
             $(TEST64_OBJ:.o=.d) $(BENCH_OBJ:.o=.d))
