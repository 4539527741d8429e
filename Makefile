# gaitsim: library, tools, tests and benchmarks.
#   make          libraries build/libgaitsim.a and build/libgaitsim.so, the tools in build/
#   make shared   build/libgaitsim.so alone (soname libgaitsim.so.0)
#   make test     every test program, then one line "N passed, N failed, N skipped"
#   make run      the main job on the shipped defaults
#   make bench    benchmarks (figures, not pass/fail); with MPI, 2 ranks against 2 threads
#   make deps     install the Debian packages gaitsim needs (apt-get when root)
#   make install  headers, libraries, gaitsim.pc, tools and data under PREFIX (default
#                 /usr/local; DESTDIR=dir stages it); make uninstall removes exactly that
#   MPI=0         build without MPI, best in its own BUILD=dir (default: with Open MPI when
#                 pkg-config finds ompi-c; the tools then also run under mpirun, docs/cluster.md)
#   make check-sanitize  every test built with -fsanitize=address,undefined (build-sanitize/)
# Each public target first runs `make deps`, then builds in a sub-make so that
# pkg-config is asked only once the packages are there.

# PORTABLE=1: a library and tools for any x86-64 CPU from x86-64-v2 on (SSE4.2, POPCNT),
# in build-portable/, with the hot kernels also compiled for AVX2+FMA and chosen at start
# by __builtin_cpu_supports (src/base/cpu.h): the NN products and activations (nn_gemm.c and
# nn_act.c built once per instruction set, src/learn/nn_variant.h, src/learn/nn_dispatch.c)
# and the Thelen muscle batch (target attributes in src/muscle/muscle_thelen.c). Same bits
# as the native build on a CPU with FMA. The default build is -march=native: fastest where
# it is built.
# make install installs the build it is given: `make PORTABLE=1 install` for other machines.
PORTABLE ?= 0
BUILD   := $(if $(filter 1,$(PORTABLE)),build-portable,build)
# (-Wno-psabi: nn_simd.h's 8-lane vectors pass by value only between static inline
# functions, so the baseline's different vector ABI does not matter.)
ARCH    := $(if $(filter 1,$(PORTABLE)),-march=x86-64-v2 -mtune=generic -DGS_PORTABLE -Wno-psabi,-march=native)
CC      ?= cc
WERROR  ?=
PKGS    := ode lcm libxml-2.0 glib-2.0
SUNDIALS_LIBS := -lsundials_cvode -lsundials_nvecserial -lsundials_sunmatrixband \
                 -lsundials_sunlinsolband -lsundials_sunmatrixdense -lsundials_sunlinsoldense

ifeq ($(origin MPI),undefined)
MPI     := $(if $(shell pkg-config --exists ompi-c 2>/dev/null && echo yes),1,0)
endif
MPI_CFLAGS := $(if $(filter 1,$(MPI)),$(shell pkg-config --cflags ompi-c 2>/dev/null))
MPI_LIBS   := $(if $(filter 1,$(MPI)),$(shell pkg-config --libs ompi-c 2>/dev/null))

WARN    := -Wall -Wextra -Wshadow -Wno-unused-parameter $(if $(WERROR),-Werror)
# OPT: any of -O0 to -O3 (results are the same bits at each, docs/reliability.md);
# SANITIZE: e.g. address,undefined (make check-sanitize builds with it in build-sanitize/).
OPT      ?= -O2
SANITIZE ?=
CFLAGS  ?= -g
CFLAGS  += $(OPT) $(if $(SANITIZE),-fsanitize=$(SANITIZE) -fno-omit-frame-pointer -fno-sanitize-recover=all)
CFLAGS  += -std=c11 -D_GNU_SOURCE $(ARCH) -fno-math-errno -pthread -MMD -MP $(WARN) \
           -Iinclude -Isrc -I$(BUILD)/gen $(shell pkg-config --cflags $(PKGS) 2>/dev/null) $(MPI_CFLAGS)
LDLIBS  := $(shell pkg-config --libs $(PKGS) 2>/dev/null) $(SUNDIALS_LIBS) $(MPI_LIBS) -lm -lpthread

# The library's sources, one folder per layer (README.md, Layout): src/base/ (files, JSON,
# random numbers, statistics, threads, the job), src/model/ (the .osim model, kinematics,
# muscle paths), src/physics/ (the ODE simulation, terrain), src/muscle/ (muscle models and
# their integration, the musculoskeletal step), src/learn/ (networks, PPO, checkpoints),
# src/task/ (the gait task, measures, the bindings' gym), src/train/, src/eval/, src/stream/.
# Private headers live beside their files and are included by their path under src/
# (#include "physics/sim_internal.h", -Isrc), from any folder; public ones are
# include/gaitsim/*.h. Objects mirror the folders (build/obj/physics/sim_step.o); base
# names must be unique across folders all the same (one archive member per name).
LIB_SRC   := $(filter-out src/base/dist_$(if $(filter 1,$(MPI)),serial,mpi).c,$(wildcard src/*/*.c))
ifneq ($(words $(notdir $(LIB_SRC))),$(words $(sort $(notdir $(LIB_SRC)))))
$(error two files in src/*/ share a name: $(sort $(notdir $(LIB_SRC))))
endif
LIB_OBJ   := $(LIB_SRC:src/%.c=$(BUILD)/obj/%.o)
# A portable build: nn_gemm and nn_act twice (baseline, avx2) and nn_dispatch; else no
# nn_dispatch.
NN_KERNELS := learn/nn_gemm learn/nn_act
ifeq ($(PORTABLE),1)
LIB_OBJ   := $(filter-out $(NN_KERNELS:%=$(BUILD)/obj/%.o),$(LIB_OBJ)) \
             $(foreach k,$(NN_KERNELS),$(BUILD)/obj/$(k)_baseline.o $(BUILD)/obj/$(k)_avx2.o)
else
LIB_OBJ   := $(filter-out $(BUILD)/obj/learn/nn_dispatch.o,$(LIB_OBJ))
endif
TOOL_SRC  := $(wildcard tools/*.c)
TOOLS     := $(TOOL_SRC:tools/%.c=$(BUILD)/%)
TEST_SRC  := $(filter-out $(if $(filter 1,$(MPI)),,tests/test_mpi.c),$(wildcard tests/test_*.c))
TESTS     := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
# test_nn_gemm again with the product and activation code built at -O0 and -O3 (the rest of
# the library as built): its thread-count checks must hold at every level, not only -O2.
NN_LEVEL_TESTS := $(BUILD)/tests/test_nn_gemm_O0 $(BUILD)/tests/test_nn_gemm_O3
TESTS     += $(NN_LEVEL_TESTS)
# Shell tests (tests/test_*.sh: headers, exported symbols, a staged install), run after the
# programs with the build's directory and make command in the environment.
TEST_SCRIPTS := $(wildcard tests/test_*.sh)
BENCH_SRC := $(wildcard bench/bench_*.c)
BENCHES   := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%) $(BUILD)/bench/bench_quickstep_locked
LIB       := $(BUILD)/libgaitsim.a

# The shared library: libgaitsim.so.$(SO_VERSION), soname libgaitsim.so.$(SO_MAJOR), and the
# two symlinks. src/libgaitsim.map exports the public API (gs_* in include/gaitsim/*.h, the
# generated LCM types, dRandInt) and hides the rest. One set of position-independent objects
# serves both libraries (PIC: bench figures with and without it in docs/reliability.md);
# -fno-semantic-interposition lets the compiler inline and call the library's own functions
# directly, as in the static archive.
SO_MAJOR  := 0
SO_VERSION := $(SO_MAJOR).1.0
SHLIB     := $(BUILD)/libgaitsim.so
SHLIB_REAL := $(SHLIB).$(SO_VERSION)
LIB_MAP   := src/libgaitsim.map
PIC       := -fPIC -fno-semantic-interposition

# LCM message types: lcm/<name>.lcm holds `package gaitsim;` and one `struct <name>`;
# lcm-gen writes build/gen/gaitsim_<name>.{c,h}, compiled into the library.
LCM_DEFS  := $(wildcard lcm/*.lcm)
LCM_C     := $(LCM_DEFS:lcm/%.lcm=$(BUILD)/gen/gaitsim_%.c)
LCM_H     := $(LCM_C:.c=.h)
LIB_OBJ   += $(LCM_C:$(BUILD)/gen/%.c=$(BUILD)/obj/gen_%.o)
BENCH_LDLIBS := -lopenblas

.PHONY: all deps shared install uninstall test run bench clean build-all build-shared build-tests build-bench \
        check-sanitize run-sanitized FORCE
.DEFAULT_GOAL := all

all: deps
	@$(MAKE) --no-print-directory build-all

deps:
	@sh scripts/deps.sh

shared: deps
	@$(MAKE) --no-print-directory build-shared

test: deps
	@$(MAKE) --no-print-directory build-all build-tests $(BUILD)/tests/gym_trace
	@GAITSIM_BUILD=$(BUILD) GAITSIM_MAKE='$(MAKE) BUILD=$(BUILD) MPI=$(MPI)' sh scripts/run_tests.sh $(TESTS) $(TEST_SCRIPTS)

# The whole suite built with AddressSanitizer and UndefinedBehaviorSanitizer (LeakSanitizer
# on) in build-sanitize/, at -O1; docs/reliability.md has its figures. The test list is
# the sanitized build's own (run-sanitized runs inside the sub-make); MPI=0: an MPI
# library's own allocations are not gaitsim's to check.
SAN_BUILD := build-sanitize
check-sanitize: deps
	@$(MAKE) --no-print-directory BUILD=$(SAN_BUILD) OPT=-O1 SANITIZE=address,undefined MPI=0 \
	    build-all build-tests run-sanitized

run-sanitized:
	@sh scripts/check_sanitize.sh $(TESTS:$(BUILD)/%=build/%)

run: deps
	@$(MAKE) --no-print-directory build-all
	@sh scripts/run.sh

bench: deps
	@sh scripts/deps.sh libopenblas-dev
	@$(MAKE) --no-print-directory build-all build-bench
	@for b in $(BENCHES); do echo "== $$b"; $$b || exit 1; done
	@$(if $(filter 1,$(MPI)),echo "== scripts/bench_mpi.sh"; sh scripts/bench_mpi.sh,echo "(built without MPI: no 2-rank figures)")

# $(LCM_H): targets of their own, so that make keeps them (as intermediates it deleted
# them): make install copies them, gaitsim/stream_msg.h includes them.
build-all: $(LIB) $(SHLIB) $(TOOLS) $(LCM_H)
build-shared: $(SHLIB)
build-tests: $(TESTS)
build-bench: $(BENCHES)

$(LIB): $(LIB_OBJ)
	@mkdir -p $(@D)
	$(AR) rcs $@ $^

# --no-undefined: every symbol the library needs comes from $(LDLIBS).
$(SHLIB_REAL): $(LIB_OBJ) $(LIB_MAP)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -shared -Wl,-soname,libgaitsim.so.$(SO_MAJOR) -Wl,--version-script=$(LIB_MAP) \
	    -Wl,--no-undefined $(LIB_OBJ) -o $@ $(LDLIBS)

$(SHLIB): $(SHLIB_REAL)
	ln -sf $(<F) $(BUILD)/libgaitsim.so.$(SO_MAJOR)
	ln -sf libgaitsim.so.$(SO_MAJOR) $@

# Every object depends on the compile command (build/cflags, rewritten only when it
# changes), so a build after a change of flags (PIC, -march, -O) recompiles everything.
$(BUILD)/cflags: FORCE
	@mkdir -p $(@D)
	@printf '%s\n' '$(CC) $(CFLAGS) $(PIC)' > $@.tmp
	@if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv -f $@.tmp $@; fi

$(BUILD)/obj/%.o: src/%.c $(BUILD)/cflags | $(LCM_H) $(BUILD)/gen/gs_datadir.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PIC) -c $< -o $@

# The two variants of a portable build's NN kernels (src/learn/nn_variant.h).
$(BUILD)/obj/%_baseline.o: src/%.c src/learn/nn_variant.h $(BUILD)/cflags | $(LCM_H)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PIC) -include learn/nn_variant.h -DGS_NN_VARIANT=baseline -c $< -o $@

$(BUILD)/obj/%_avx2.o: src/%.c src/learn/nn_variant.h $(BUILD)/cflags | $(LCM_H)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PIC) -mavx2 -mfma -include learn/nn_variant.h -DGS_NN_VARIANT=avx2 -c $< -o $@

$(BUILD)/gen/gaitsim_%.c $(BUILD)/gen/gaitsim_%.h: lcm/%.lcm
	@mkdir -p $(@D)
	lcm-gen -c --c-cpath $(BUILD)/gen --c-hpath $(BUILD)/gen $<

# lcm-gen's code memcpy()s empty arrays from and to NULL (undefined in C, harmless in
# glibc): UBSan's nonnull check is off for the generated files only.
$(BUILD)/obj/gen_%.o: $(BUILD)/gen/%.c $(BUILD)/cflags | $(LCM_H)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PIC) $(if $(SANITIZE),-fno-sanitize=nonnull-attribute) -Wno-unused-parameter -c $< -o $@

$(BUILD)/%: tools/%.c $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< -o $@ $(LIB) $(LDLIBS)

$(BUILD)/tests/%: tests/%.c tests/gs_test.h $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< -o $@ $(LIB) $(LDLIBS)

$(NN_LEVEL_TESTS): $(BUILD)/tests/test_nn_gemm_%: tests/test_nn_gemm.c src/learn/nn_gemm.c src/learn/nn_act.c src/learn/nn_mlp.c src/learn/nn_simd.h \
                   tests/gs_test.h $(LIB)
	@mkdir -p $(@D)
	$(CC) $(filter-out $(OPT) -MMD -MP,$(CFLAGS)) -$* $(filter %.c,$^) -o $@ $(LIB) $(LDLIBS)

# test_ode_rand links libode before libgaitsim.so, so that libode's dRandInt wins and the
# library takes its locked way (src/physics/sim_build.c); the other tests link the archive.
$(BUILD)/tests/test_ode_rand: tests/test_ode_rand.c tests/gs_test.h $(SHLIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< -o $@ -Wl,--no-as-needed -lode -Wl,--as-needed -L$(BUILD) -lgaitsim -Wl,-rpath,$(abspath $(BUILD)) $(LDLIBS)

# bench_quickstep again, linked like test_ode_rand: the locked way's throughput.
$(BUILD)/bench/bench_quickstep_locked: bench/bench_quickstep.c $(SHLIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< -o $@ -Wl,--no-as-needed -lode -Wl,--as-needed -L$(BUILD) -lgaitsim -Wl,-rpath,$(abspath $(BUILD)) $(LDLIBS)

$(BUILD)/bench/%: bench/%.c $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< -o $@ $(LIB) $(LDLIBS) $(BENCH_LDLIBS)

clean:
	rm -rf $(BUILD) build-portable $(SAN_BUILD) $(FUZZ_BUILD)

# ---- install ----
# PREFIX/include/gaitsim.h and gaitsim/*.h (with the generated LCM headers that
# gaitsim/stream_msg.h includes), PREFIX/lib/libgaitsim.{a,so*} and pkgconfig/gaitsim.pc,
# the tools in PREFIX/bin, and the data the tools look for (gaitsim/datadir.h) in
# PREFIX/share/gaitsim: models/, data/ (reference walks, EMG, published counts) and
# data/controllers/. scripts/install.sh installs the list INSTALL_LIST prints ("mode
# source destination") and keeps a manifest, which make uninstall follows. The datadir
# is compiled in (build/gen/gs_datadir.h, rewritten only when PREFIX changes).
# The libraries are the build's own: -march=native unless PORTABLE=1 (see above).
PREFIX   ?= /usr/local
DESTDIR  ?=
DATADIR  := $(PREFIX)/share/gaitsim
PC_REQUIRES_PRIVATE := ode glib-2.0 libxml-2.0 $(if $(filter 1,$(MPI)),ompi-c)
PC_LIBS_PRIVATE := $(SUNDIALS_LIBS) -lm -lpthread
DATA_FILES := $(wildcard models/*.osim models/README.md data/*.mot data/*.sto data/*.csv data/README.md \
                         data/controllers/*)

$(BUILD)/gen/gs_datadir.h: FORCE
	@mkdir -p $(@D)
	@printf '#define GS_DATADIR "%s"\n' '$(DATADIR)' > $@.tmp
	@if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv -f $@.tmp $@; fi

$(BUILD)/gaitsim.pc: src/gaitsim.pc.in FORCE
	@sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@VERSION@|$(SO_VERSION)|' \
	    -e 's|@REQUIRES_PRIVATE@|$(PC_REQUIRES_PRIVATE)|' -e 's|@LIBS_PRIVATE@|$(PC_LIBS_PRIVATE)|' $< > $@

define INSTALL_LIST
$(foreach f,include/gaitsim.h $(wildcard include/gaitsim/*.h),644 $(f) $(f)
)$(foreach f,$(LCM_H),644 $(f) include/gaitsim/$(notdir $(f))
)644 $(LIB) lib/libgaitsim.a
755 $(SHLIB_REAL) lib/$(notdir $(SHLIB_REAL))
link $(notdir $(SHLIB_REAL)) lib/libgaitsim.so.$(SO_MAJOR)
link libgaitsim.so.$(SO_MAJOR) lib/libgaitsim.so
644 $(BUILD)/gaitsim.pc lib/pkgconfig/gaitsim.pc
$(foreach f,$(TOOLS),755 $(f) bin/$(notdir $(f))
)$(foreach f,$(DATA_FILES),644 $(f) share/gaitsim/$(f)
)
endef
export INSTALL_LIST

install: deps
	@$(MAKE) --no-print-directory build-all $(BUILD)/gaitsim.pc
	@printf '%s' "$$INSTALL_LIST" | sh scripts/install.sh install '$(DESTDIR)$(PREFIX)'

uninstall:
	@sh scripts/install.sh uninstall '$(DESTDIR)$(PREFIX)'

FORCE:

-include $(wildcard $(BUILD)/obj/*.d $(BUILD)/obj/*/*.d $(BUILD)/*.d $(BUILD)/tests/*.d $(BUILD)/bench/*.d)

# libFuzzer targets of the loaders (fuzz/fuzz_*.c), built with clang in build-fuzz/ with
# -fsanitize=fuzzer,address,undefined and run FUZZ_SECONDS each (scripts/fuzz.sh, seeded
# from models/, data/ and tests/fuzz/). Not part of make test or CI; installs clang.
FUZZ_BUILD   := build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_TARGETS := $(patsubst fuzz/%.c,%,$(wildcard fuzz/fuzz_*.c))
.PHONY: fuzz build-fuzz-targets
fuzz: deps
	@sh scripts/deps.sh clang libclang-rt-14-dev
	@$(MAKE) --no-print-directory BUILD=$(FUZZ_BUILD) CC=clang OPT=-O1 SANITIZE=address,undefined,fuzzer-no-link \
	    MPI=0 build-fuzz-targets
	@sh scripts/fuzz.sh $(FUZZ_BUILD) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

build-fuzz-targets: $(FUZZ_TARGETS:%=$(BUILD)/fuzz/%)

$(BUILD)/fuzz/%: fuzz/%.c fuzz/fuzz.h $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -fsanitize=fuzzer $< -o $@ $(LIB) $(LDLIBS)
