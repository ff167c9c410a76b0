# Makefile — PaNDaS in C.  One hand-written Makefile (see README "Building").
#
#   make            library build/libpandas.a and command build/pandas
#   make test       build and run the test suite (float build + double gradient-check build)
#   make asan       the same suite under AddressSanitizer + UndefinedBehaviorSanitizer
#   make tsan       the server's tests and a short concurrent load under ThreadSanitizer
#   make bench      benchmarks, with the PyTorch reference measured in the same run
#   make demo       the main job on the embedded synthetic data
#   make native     the same build for this machine's CPU only (-march=native) in BUILD/native
#   make install PREFIX=/usr/local   libpandas.a, libpandas.so (versioned soname), pandas.h,
#                   pandas.pc (pkg-config), the command, the shipped models and the editor page
#                   (when `make web` built it) under PREFIX/share/pandas; `make uninstall` removes
#                   them
#   make examples   the programs of examples/ built against the installed header and pkg-config
#   make web        the editor page of `pandas serve` (npm ci + esbuild -> BUILD/web); needs npm
#   make test-web   the page in headless Debian chromium against the real server (needs npm)
#   make test-readme  README.md's "A session" run as written (tools/readme-session.sh, ~4 min)
#   make test-python  pip install ./python offline into a fresh venv, the package and
#                   docs/python.md's example run from outside the tree (tools/test-python.sh)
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
.DEFAULT_GOAL := all
CC      ?= cc
OPT     ?= -O2
# MARCH: the target CPU.  Empty (the default) compiles for the architecture's baseline (x86-64:
# SSE2), so that the library and the command run on every CPU of it, an installed copy included.
# The fast paths are chosen at run time: oneDNN and OpenBLAS pick their kernels for the CPU, and
# the library's own vectorised loops marked PN_SIMD_CLONES (src/core/simd.h) carry AVX2 and
# AVX-512 variants that the loader picks.  `make native` builds BUILD/native with -march=native
# (this machine only; `make install BUILD=build/native MARCH=-march=native` installs that build).
MARCH   ?=
MULTIARCH := $(shell $(CC) -print-multiarch 2>/dev/null || echo x86_64-linux-gnu)

WARN    = -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes -Wno-unused-parameter
ifeq ($(WERROR),1)
WARN   += -Werror
endif
CPPFLAGS = -Iinclude -Isrc -Itests -I/usr/include/suitesparse -I/usr/include/hdf5/serial \
           -D_XOPEN_SOURCE=700 -MMD -MP -I$(BUILD)/gen
# -ffile-prefix-map: the debug information names the sources relative to the checkout (no build
# path in what is installed).
CFLAGS  = -std=c11 $(OPT) -g $(MARCH) -fopenmp $(WARN) $(SAN) -ffile-prefix-map=$(CURDIR)=.
# OpenBLAS: the OpenMP build (Debian libopenblas0-openmp), whatever the system's alternatives
# point to.  Its threads are the same libgomp pool as the library's own OpenMP loops (the
# pthread build keeps a second pool spinning in sched_yield, and the two fought over the cores;
# docs/nn.md "Threading").  The executables carry an RPATH (not RUNPATH: it also covers the
# libraries' own dependencies) to its directory and name libblas.so.3 / liblapack.so.3
# themselves, so that CHOLMOD, ARPACK and LAPACKE bind to the same copy.  OPENBLAS_DIR= (empty)
# links whatever the alternatives select instead.
OPENBLAS_DIR ?= /usr/lib/$(MULTIARCH)/openblas-openmp
BLAS_RPATH = $(if $(OPENBLAS_DIR),-Wl$(comma)--disable-new-dtags$(comma)-rpath$(comma)$(OPENBLAS_DIR))
comma := ,
LDFLAGS = -fopenmp $(SAN) -L/usr/lib/$(MULTIARCH)/hdf5/serial $(BLAS_RPATH)
LDLIBS  = -lcholmod -lamd -lcolamd -lcamd -lccolamd -lsuitesparseconfig -larpack -llapacke -ldnnl \
          -Wl,--push-state,--no-as-needed -lopenblas -llapack -lblas -Wl,--pop-state \
          -lpng -lcjson -lhdf5 -lmicrohttpd -lpthread -lz -lm

# MPI (src/train/dist.c, data-parallel training): Open MPI's compile and link flags from its
# wrapper, asked when a recipe runs (after tools/setup-deps.sh installed it).  Every binary links
# libmpi; without a launcher it makes no MPI call (src/train/dist.h).  No mpicc: dist.c is built
# with PN_NO_MPI (single process only).
MPI_CFLAGS = $(shell mpicc --showme:compile 2>/dev/null || echo -DPN_NO_MPI)
MPI_LIBS   = $(shell mpicc --showme:link 2>/dev/null)
LDLIBS    += $(MPI_LIBS)

LIB_SRC  := $(sort $(filter-out src/cli/%,$(wildcard src/*/*.c)))
# The public API (src/api, include/pandas.h) is the float build's: the double gradient-check
# library leaves it out.
LIB64_SRC:= $(filter-out src/api/%,$(LIB_SRC))
CLI_SRC  := $(sort $(wildcard src/cli/*.c))
TEST_SRC := $(sort $(wildcard tests/*.c))
BENCH_SRC:= $(sort $(wildcard bench/*.c))

LIB_OBJ   := $(LIB_SRC:%.c=$(BUILD)/obj/%.o)
LIB64_OBJ := $(LIB64_SRC:%.c=$(BUILD)/obj64/%.o)
LIBPIC_OBJ:= $(LIB_SRC:%.c=$(BUILD)/objpic/%.o)
CLI_OBJ   := $(CLI_SRC:%.c=$(BUILD)/obj/%.o)
TEST_OBJ  := $(TEST_SRC:%.c=$(BUILD)/obj/%.o)
TEST64_OBJ:= $(TEST_SRC:%.c=$(BUILD)/obj64/%.o)
BENCH_OBJ := $(BENCH_SRC:%.c=$(BUILD)/obj/%.o)

DEPS_STAMP := $(BUILD)/.deps-ok

# The flags that change the code (compiler, OPT, MARCH, SAN), recorded in BUILD/gen/flags:
# rewritten only when they change, and a prerequisite of every object, so that another MARCH,
# OPT or SAN in the same BUILD rebuilds everything (never a mix of -march=native and baseline
# objects).  The library reports them (pn_build_flags, `pandas --version`).
BUILD_FLAGS := $(strip $(CC) $(OPT) $(MARCH) $(SAN))
FLAGS_STAMP := $(BUILD)/gen/flags
$(FLAGS_STAMP): FORCE
	@mkdir -p $(dir $@)
	@printf '%s\n' '$(BUILD_FLAGS)' > $@.tmp; \
	if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; fi

# Shared library: libpandas.so.$(SOVERSION) (soname) -> libpandas.so.$(VERSION); libpandas.so
# is the link-time name.  The version follows PANDAS_VERSION_* in include/pandas.h.
VERSION   := $(shell sed -n 's/^\#define PANDAS_VERSION_STRING "\(.*\)"/\1/p' include/pandas.h)
SOVERSION := $(firstword $(subst ., ,$(VERSION)))
SONAME    := libpandas.so.$(SOVERSION)
PREFIX  ?= /usr/local
LIBDIR  ?= $(PREFIX)/lib
INCDIR  ?= $(PREFIX)/include
BINDIR  ?= $(PREFIX)/bin
PCDIR   ?= $(LIBDIR)/pkgconfig
PC_LIBS_PRIVATE := -fopenmp $(LDFLAGS:-fopenmp=) $(LDLIBS)

.PHONY: all test test-readme test-python asan tsan bench demo models clean FORCE deps fixtures install uninstall shared examples web test-web \
        blender-addon test-blender native \
        fuzz fuzz-ci fuzz-build fuzz-corpus valgrind
all: $(BUILD)/pandas $(BUILD)/libpandas.a $(BUILD)/libpandas.so
shared: $(BUILD)/libpandas.so

deps: $(DEPS_STAMP)
$(DEPS_STAMP): tools/setup-deps.sh
	@mkdir -p $(BUILD)
	@sh tools/setup-deps.sh build
	@touch $@

$(BUILD)/obj/%.o: %.c $(FLAGS_STAMP) | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/obj64/%.o: %.c $(FLAGS_STAMP) | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -DPN_REAL_DOUBLE $(CFLAGS) -c $< -o $@

$(BUILD)/objpic/%.o: %.c $(FLAGS_STAMP) | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -fPIC -c $< -o $@

$(BUILD)/obj/src/train/dist.o $(BUILD)/obj64/src/train/dist.o $(BUILD)/objpic/src/train/dist.o \
    $(BUILD)/obj-hooks/src/train/dist.o $(BUILD)/obj64-hooks/src/train/dist.o: CPPFLAGS += $(MPI_CFLAGS)

# `--model NAME` finds models/NAME.safetensors of this source tree (src/model/model_io.h).  The
# installed library and command are linked with their own copy of that object instead (below):
# it searches PREFIX/share/pandas/models and names no build path.
$(BUILD)/obj/src/model/model_io.o $(BUILD)/obj64/src/model/model_io.o $(BUILD)/objpic/src/model/model_io.o: \
    CPPFLAGS += -DPN_SOURCE_DIR='"$(CURDIR)"'

# The build flags as the library reports them (src/core/buildinfo.c).
$(BUILD)/obj/src/core/buildinfo.o $(BUILD)/obj64/src/core/buildinfo.o \
    $(BUILD)/objpic/src/core/buildinfo.o: \
    CPPFLAGS += -DPN_BUILD_FLAGS='"$(BUILD_FLAGS)"'

# The source revision (src/core/revision.c): rewritten only when `git describe` changes.
$(BUILD)/gen/git_rev.h: FORCE
	@mkdir -p $(dir $@)
	@r=$$(git -C "$(CURDIR)" describe --always --dirty 2>/dev/null || echo unknown); \
	printf '#define PN_GIT_REV "%s"\n' "$$r" > $@.tmp; \
	if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; fi
FORCE:
$(BUILD)/obj/src/core/revision.o $(BUILD)/obj64/src/core/revision.o $(BUILD)/objpic/src/core/revision.o \
    $(BUILD)/obj-hooks/src/core/revision.o: $(BUILD)/gen/git_rev.h

$(BUILD)/libpandas.a: $(LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(BUILD)/libpandas64.a: $(LIB64_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(BUILD)/libpandas.so: $(LIBPIC_OBJ) src/api/libpandas.map
	$(CC) -shared -Wl,-soname,$(SONAME) -Wl,--version-script=src/api/libpandas.map $(LDFLAGS) -o $(BUILD)/libpandas.so.$(VERSION) \
	    $(LIBPIC_OBJ) $(LDLIBS)
	ln -sf libpandas.so.$(VERSION) $(BUILD)/$(SONAME)
	ln -sf libpandas.so.$(VERSION) $@

$(BUILD)/pandas.pc: Makefile include/pandas.h
	@mkdir -p $(BUILD)
	printf '%s\n' 'prefix=$(PREFIX)' 'libdir=$(LIBDIR)' 'includedir=$(INCDIR)' '' \
	    'Name: pandas' 'Description: PaNDaS in C: learned partial non-rigid mesh deformations' \
	    'Version: $(VERSION)' 'Libs: -L$${libdir} -lpandas' \
	    'Libs.private: $(PC_LIBS_PRIVATE)' 'Cflags: -I$${includedir}' > $@

# ---- install -------------------------------------------------------------------------------
# Installs into $(DESTDIR)$(PREFIX).  pandas.pc is regenerated for each PREFIX.  The shipped
# models (models/: the .safetensors, their templates, the held-out numbers and models/README.md
# with their licence) go to MODELSDIR, the editor page that `make web` built (WEB_BUILD) to
# WEBDIR, where an installed `pandas serve` finds it (<binary>/../share/pandas/web).
#
# The installed library and command are linked from the build's objects, but for one:
# src/model/model_io.c compiled again for the prefix (BUILD/inst; PN_MODELS_DIR = MODELSDIR and
# no PN_SOURCE_DIR), so that `--model hand` finds MODELSDIR/hand.safetensors ($PANDAS_MODELS
# first) and nothing installed names the build folder.  BUILD/inst/prefix records MODELSDIR: a
# new PREFIX recompiles that object only.
DATADIR   ?= $(PREFIX)/share/pandas
MODELSDIR ?= $(DATADIR)/models
WEBDIR    ?= $(DATADIR)/web
WEB_BUILD ?= $(BUILD)/web
MODEL_FILES := $(sort $(wildcard models/*.safetensors models/*.ply models/*.txt models/*.tsv)) \
               models/README.md
INST := $(BUILD)/inst
INST_LIB_OBJ := $(filter-out $(BUILD)/obj/src/model/model_io.o,$(LIB_OBJ)) \
                $(INST)/obj/src/model/model_io.o
INST_PIC_OBJ := $(filter-out $(BUILD)/objpic/src/model/model_io.o,$(LIBPIC_OBJ)) \
                $(INST)/objpic/src/model/model_io.o

$(INST)/prefix: FORCE
	@mkdir -p $(dir $@)
	@printf '%s\n' '$(MODELSDIR)' > $@.tmp; \
	if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; fi
$(INST)/obj/src/model/model_io.o: src/model/model_io.c $(INST)/prefix $(FLAGS_STAMP) | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -DPN_MODELS_DIR='"$(MODELSDIR)"' $(CFLAGS) -c $< -o $@
$(INST)/objpic/src/model/model_io.o: src/model/model_io.c $(INST)/prefix $(FLAGS_STAMP) | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -DPN_MODELS_DIR='"$(MODELSDIR)"' $(CFLAGS) -fPIC -c $< -o $@
$(INST)/libpandas.a: $(INST_LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^
$(INST)/libpandas.so.$(VERSION): $(INST_PIC_OBJ) src/api/libpandas.map
	$(CC) -shared -Wl,-soname,$(SONAME) -Wl,--version-script=src/api/libpandas.map $(LDFLAGS) -o $@ \
	    $(INST_PIC_OBJ) $(LDLIBS)
$(INST)/pandas: $(CLI_OBJ) $(INST)/libpandas.a
	$(CC) $(LDFLAGS) -o $@ $(CLI_OBJ) $(INST)/libpandas.a $(LDLIBS)

install: $(INST)/libpandas.a $(INST)/libpandas.so.$(VERSION) $(INST)/pandas
	@rm -f $(BUILD)/pandas.pc
	$(MAKE) --no-print-directory BUILD=$(BUILD) PREFIX=$(PREFIX) $(BUILD)/pandas.pc
	install -d $(DESTDIR)$(LIBDIR) $(DESTDIR)$(INCDIR) $(DESTDIR)$(BINDIR) $(DESTDIR)$(PCDIR) \
	    $(DESTDIR)$(MODELSDIR)
	install -m 644 $(INST)/libpandas.a $(DESTDIR)$(LIBDIR)/libpandas.a
	install -m 755 $(INST)/libpandas.so.$(VERSION) $(DESTDIR)$(LIBDIR)/libpandas.so.$(VERSION)
	ln -sf libpandas.so.$(VERSION) $(DESTDIR)$(LIBDIR)/$(SONAME)
	ln -sf libpandas.so.$(VERSION) $(DESTDIR)$(LIBDIR)/libpandas.so
	install -m 644 include/pandas.h $(DESTDIR)$(INCDIR)/pandas.h
	install -m 644 $(BUILD)/pandas.pc $(DESTDIR)$(PCDIR)/pandas.pc
	install -m 755 $(INST)/pandas $(DESTDIR)$(BINDIR)/pandas
	install -m 644 $(MODEL_FILES) $(DESTDIR)$(MODELSDIR)/
	@if [ -f $(WEB_BUILD)/index.html ] && [ -f $(WEB_BUILD)/app.js ]; then \
	    echo "install -m 644 $(WEB_BUILD)/index.html $(WEB_BUILD)/app.js $(DESTDIR)$(WEBDIR)/"; \
	    install -d $(DESTDIR)$(WEBDIR) && \
	    install -m 644 $(WEB_BUILD)/index.html $(WEB_BUILD)/app.js $(DESTDIR)$(WEBDIR)/; \
	else \
	    echo "make install: the editor page is not built ($(WEB_BUILD) has no index.html and"; \
	    echo "  app.js): an installed \`pandas serve\` shows a page that says so.  Run \`make web\`"; \
	    echo "  (needs npm), then \`make install\` again."; \
	fi

uninstall:
	rm -f $(DESTDIR)$(LIBDIR)/libpandas.a $(DESTDIR)$(LIBDIR)/libpandas.so \
	    $(DESTDIR)$(LIBDIR)/$(SONAME) $(DESTDIR)$(LIBDIR)/libpandas.so.$(VERSION) \
	    $(DESTDIR)$(INCDIR)/pandas.h $(DESTDIR)$(PCDIR)/pandas.pc $(DESTDIR)$(BINDIR)/pandas \
	    $(addprefix $(DESTDIR)$(MODELSDIR)/,$(notdir $(MODEL_FILES))) \
	    $(DESTDIR)$(WEBDIR)/index.html $(DESTDIR)$(WEBDIR)/app.js
	@for d in $(DESTDIR)$(MODELSDIR) $(DESTDIR)$(WEBDIR) $(DESTDIR)$(DATADIR); do \
	    rmdir "$$d" 2>/dev/null || true; done

# This machine's CPU only (-march=native), in its own folder: BUILD/native/pandas and libraries.
native:
	$(MAKE) --no-print-directory BUILD=$(BUILD)/native MARCH=-march=native all

# examples/*.c compiled against an installed copy only (EXAMPLES_PREFIX, default PREFIX), with
# the flags of `pkg-config --cflags --libs pandas`; the suite does the same in a temp prefix.
EXAMPLES_PREFIX ?= $(PREFIX)
examples:
	sh examples/build.sh $(EXAMPLES_PREFIX) $(BUILD)/examples

$(BUILD)/pandas: $(CLI_OBJ) $(BUILD)/libpandas.a
	$(CC) $(LDFLAGS) -o $@ $(CLI_OBJ) $(BUILD)/libpandas.a $(LDLIBS)

# The test hooks: code under #ifdef PN_TEST_HOOKS in the files of HOOK_SRC (and nowhere else in
# src/; tools/check-owners.sh), the one mechanism.  Those files are compiled again with
# -DPN_TEST_HOOKS and linked ahead of the library into the test programs only: the suites
# (pn_tests, pn_tests_f64; the atomic-file layer's fault injection) and the command
# `pandas-hooks` (a kill in the middle of a state write, a rank killed in an all-reduce).  The
# product (libpandas.a, libpandas.so, `pandas`) has no hook.
HOOK_SRC := src/core/fileio.c src/train/train_state.c src/train/dist.c
HOOK_OBJ := $(HOOK_SRC:%.c=$(BUILD)/obj-hooks/%.o)
HOOK64_OBJ := $(HOOK_SRC:%.c=$(BUILD)/obj64-hooks/%.o)
$(BUILD)/obj-hooks/%.o: %.c $(FLAGS_STAMP) | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -DPN_TEST_HOOKS $(CFLAGS) -c $< -o $@
$(BUILD)/obj64-hooks/%.o: %.c $(FLAGS_STAMP) | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -DPN_REAL_DOUBLE -DPN_TEST_HOOKS $(CFLAGS) -c $< -o $@
# the tests see the hooks' declarations (core/fileio.h)
$(TEST_OBJ) $(TEST64_OBJ): CPPFLAGS += -DPN_TEST_HOOKS

$(BUILD)/pandas-hooks: $(CLI_OBJ) $(HOOK_OBJ) $(BUILD)/libpandas.a
	$(CC) $(LDFLAGS) -o $@ $(CLI_OBJ) $(HOOK_OBJ) $(BUILD)/libpandas.a $(LDLIBS)

$(BUILD)/pn_tests: $(TEST_OBJ) $(HOOK_OBJ) $(BUILD)/libpandas.a
	$(CC) $(LDFLAGS) -o $@ $(TEST_OBJ) $(HOOK_OBJ) $(BUILD)/libpandas.a $(LDLIBS)

$(BUILD)/pn_tests_f64: $(TEST64_OBJ) $(HOOK64_OBJ) $(BUILD)/libpandas64.a
	$(CC) $(LDFLAGS) -o $@ $(TEST64_OBJ) $(HOOK64_OBJ) $(BUILD)/libpandas64.a $(LDLIBS)

$(BUILD)/pn_bench: $(BENCH_OBJ) $(BUILD)/libpandas.a
	$(CC) $(LDFLAGS) -o $@ $(BENCH_OBJ) $(BUILD)/libpandas.a $(LDLIBS)

# The variables that select the objects' flags, for the `make install` the tests and
# tools/test-python.sh run in this BUILD (other values would rebuild every object).
PN_MAKEVARS = CC='$(CC)' OPT='$(OPT)' MARCH='$(MARCH)' SAN='$(SAN)'

# The suite: float build (all tests but the gradient checks), then the double build (gradient
# checks only); tests/run.sh prints the combined "N passed, N failed" last.  T="prefix ..."
# selects tests by name prefix.
test: $(BUILD)/pn_tests $(BUILD)/pn_tests_f64 $(BUILD)/pandas $(BUILD)/pandas-hooks \
      $(BUILD)/libpandas.so
	sh tools/check-layers.sh
	sh tools/long-functions.sh
	sh tools/check-owners.sh
	PN_BUILD=$(BUILD) PN_SAN='$(SAN)' PN_MARCH='$(MARCH)' PN_MAKEVARS="$(PN_MAKEVARS)" \
	    sh tests/run.sh $(BUILD) $(T)

asan:
	ASAN_OPTIONS=$${ASAN_OPTIONS:-detect_leaks=1} $(MAKE) BUILD=build/asan OPT=-O1 \
	    SAN="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" \
	    test

# The server's tests (tests/test_serve*.c: the HTTP front, the tables, the sweeper and a short
# bounded concurrent load on 127.0.0.1) under ThreadSanitizer, one OpenMP/BLAS thread (libgomp
# is not instrumented); any report fails (docs/reliability.md).
TSAN_SAN = -fsanitize=thread -fno-omit-frame-pointer
tsan:
	$(MAKE) BUILD=build/tsan OPT=-O1 SAN="$(TSAN_SAN)" build/tsan/pn_tests
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PANDAS_QUIET=1 \
	    TSAN_OPTIONS="halt_on_error=1 exitcode=66 suppressions=$(CURDIR)/tests/tsan.supp $${TSAN_OPTIONS:-}" build/tsan/pn_tests serve/

bench: $(BUILD)/pn_bench $(BUILD)/pandas
	@sh tools/setup-deps.sh bench
	sh bench/run.sh $(BUILD)

# The demo leaves BUILD/libpandas.so behind too: its last step runs the demo's model from Python.
demo: $(BUILD)/pandas $(BUILD)/libpandas.so
	sh tools/demo.sh $(BUILD)

# README.md's "A session" run exactly as written (about 4 minutes on 2 cores; CI runs it).
test-readme: $(BUILD)/pandas
	sh tools/readme-session.sh $(BUILD)

# The Python package as a user installs it (docs/python.md; about 20 s; CI runs it).
test-python: $(BUILD)/pandas $(BUILD)/libpandas.a $(BUILD)/libpandas.so
	PN_MAKEVARS="$(PN_MAKEVARS)" sh tools/test-python.sh $(BUILD)

# Retrains the shipped models (models/README.md): hand then body, 1 thread each (about 1.5 h
# each on 2 cores); `make models WHAT=hand` and `make models WHAT=body` in two shells train both
# at once.
models: $(BUILD)/pandas
	P=$(BUILD)/pandas sh tools/train-release.sh $(or $(WHAT),all)

# The page (web/): npm ci installs the pinned three.js, esbuild and puppeteer-core into
# web/node_modules (git-ignored), esbuild bundles web/src into BUILD/web/app.js beside
# index.html; `pandas serve` finds BUILD/web beside the binary (or --assets DIR).  The C build
# never needs npm.
WEB_SRC := $(wildcard web/src/*.js) web/index.html web/build.mjs
web: $(BUILD)/web/app.js
web/node_modules/.stamp: web/package.json web/package-lock.json
	@sh tools/setup-deps.sh web
	cd web && npm ci --no-audit --no-fund --loglevel=error
	@touch $@
$(BUILD)/web/app.js: $(WEB_SRC) web/node_modules/.stamp
	node web/build.mjs $(BUILD)/web

# The page in a real browser (Debian's chromium, headless, driven by puppeteer-core) against a
# real `pandas serve` on 127.0.0.1; the screenshot goes to BUILD/web-test/editor.png.
test-web: $(BUILD)/pandas $(BUILD)/web/app.js
	node web/test/posepicker.test.mjs
	node web/test/editor.test.mjs $(BUILD)

# ---- the Blender add-on (blender/pandas_addon, docs/blender.md) -------------------------------
# BUILD/pandas_addon.zip for Blender's Preferences > Add-ons > Install: the add-on, pandasmesh,
# the shared library as lib/libpandas.so.0 (debug info stripped; it links the system's OpenBLAS,
# SuiteSparse... as the build does) and the shipped models with their templates.
ADDON_STAGE := $(BUILD)/blender-addon/pandas_addon
ADDON_MODELS := models/hand.safetensors models/body.safetensors models/hand_template.ply \
                models/body_template.ply
blender-addon: $(BUILD)/pandas_addon.zip
$(BUILD)/pandas_addon.zip: $(wildcard blender/pandas_addon/*.py) $(wildcard python/pandasmesh/*.py) \
                           $(BUILD)/libpandas.so $(ADDON_MODELS)
	rm -rf $(BUILD)/blender-addon
	mkdir -p $(ADDON_STAGE)/pandasmesh $(ADDON_STAGE)/lib $(ADDON_STAGE)/models
	cp blender/pandas_addon/*.py $(ADDON_STAGE)/
	cp python/pandasmesh/*.py $(ADDON_STAGE)/pandasmesh/
	strip --strip-debug -o $(ADDON_STAGE)/lib/libpandas.so.0 $(BUILD)/libpandas.so.$(VERSION)
	cp $(ADDON_MODELS) $(ADDON_STAGE)/models/
	rm -f $@ $@.tmp
	cd $(BUILD)/blender-addon && /usr/bin/python3 -m zipfile -c $(abspath $@).tmp pandas_addon
	mv $@.tmp $@

# The add-on in Debian's Blender, headless (tests/blender/test_addon.py): installed from the zip
# into a Blender user folder of its own under BUILD/blender-test, checked against the CLI.
test-blender: $(BUILD)/pandas $(BUILD)/pandas_addon.zip
	@sh tools/setup-deps.sh blender
	rm -rf $(BUILD)/blender-test
	PN_BUILD=$(BUILD) BLENDER_USER_CONFIG=$(abspath $(BUILD))/blender-test/config \
	    BLENDER_USER_SCRIPTS=$(abspath $(BUILD))/blender-test/scripts \
	    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_addon.py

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

$(FUZZ_BUILD)/obj/src/train/dist.o: CPPFLAGS += $(MPI_CFLAGS)
$(FUZZ_BUILD)/obj/src/core/buildinfo.o: CPPFLAGS += -DPN_BUILD_FLAGS='"$(FUZZ_CC) -O1 (fuzzing)"'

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
# under valgrind memcheck, in its own build for the baseline CPU (valgrind does not know AVX-512;
# the PN_SIMD_CLONES loops see valgrind's CPU, which has no AVX-512 either).  Children (the
# `pandas` command the CLI tests run) are traced too.
VALGRIND_TESTS ?= core/ mesh/ data/npy data/manifest fault/ ckpt/ edit_mask/ render/png \
                  render/gif_roundtrip geom/operators_cache linalg/ train/resume_is_exact
valgrind:
	@sh tools/setup-deps.sh valgrind
	$(MAKE) BUILD=build/valgrind MARCH= OPT=-O1 build/valgrind/pn_tests build/valgrind/pandas
	sh tools/valgrind.sh build/valgrind $(VALGRIND_TESTS)

clean:
	rm -rf build

-include $(wildcard $(HOOK_OBJ:.o=.d) $(HOOK64_OBJ:.o=.d) $(LIB_OBJ:.o=.d) $(INST)/obj/src/model/model_io.d \
             $(INST)/objpic/src/model/model_io.d $(LIB64_OBJ:.o=.d) $(LIBPIC_OBJ:.o=.d) \
             $(CLI_OBJ:.o=.d) $(TEST_OBJ:.o=.d) \
             $(TEST64_OBJ:.o=.d) $(BENCH_OBJ:.o=.d) $(FUZZ_LIB_OBJ:.o=.d))
