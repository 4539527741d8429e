# gaitsim: library, tools, tests and benchmarks.
#   make          library build/libgaitsim.a and the tools in build/
#   make test     every test program, then one line "N passed, N failed"
#   make run      the main job on the shipped defaults
#   make bench    benchmarks (figures, not pass/fail); with MPI, 2 ranks against 2 threads
#   make deps     install the Debian packages gaitsim needs (apt-get when root)
#   MPI=0         build without MPI, best in its own BUILD=dir (default: with Open MPI when
#                 pkg-config finds ompi-c; the tools then also run under mpirun, docs/cluster.md)
# Each public target first runs `make deps`, then builds in a sub-make so that
# pkg-config is asked only once the packages are there.

BUILD   := build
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
CFLAGS  ?= -O2 -g
CFLAGS  += -std=c11 -D_GNU_SOURCE -march=native -fno-math-errno -pthread -MMD -MP $(WARN) \
           -Iinclude -I$(BUILD)/gen $(shell pkg-config --cflags $(PKGS) 2>/dev/null) $(MPI_CFLAGS)
LDLIBS  := $(shell pkg-config --libs $(PKGS) 2>/dev/null) $(SUNDIALS_LIBS) $(MPI_LIBS) -lm -lpthread

LIB_SRC   := $(filter-out src/dist_$(if $(filter 1,$(MPI)),serial,mpi).c,$(wildcard src/*.c))
LIB_OBJ   := $(LIB_SRC:src/%.c=$(BUILD)/obj/%.o)
TOOL_SRC  := $(wildcard tools/*.c)
TOOLS     := $(TOOL_SRC:tools/%.c=$(BUILD)/%)
TEST_SRC  := $(filter-out $(if $(filter 1,$(MPI)),,tests/test_mpi.c),$(wildcard tests/test_*.c))
TESTS     := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
BENCH_SRC := $(wildcard bench/bench_*.c)
BENCHES   := $(BENCH_SRC:bench/%.c=$(BUILD)/bench/%)
LIB       := $(BUILD)/libgaitsim.a

# LCM message types: lcm/<name>.lcm holds `package gaitsim;` and one `struct <name>`;
# lcm-gen writes build/gen/gaitsim_<name>.{c,h}, compiled into the library.
LCM_DEFS  := $(wildcard lcm/*.lcm)
LCM_C     := $(LCM_DEFS:lcm/%.lcm=$(BUILD)/gen/gaitsim_%.c)
LCM_H     := $(LCM_C:.c=.h)
LIB_OBJ   += $(LCM_C:$(BUILD)/gen/%.c=$(BUILD)/obj/gen_%.o)
BENCH_LDLIBS := -lopenblas

.PHONY: all deps test run bench clean build-all build-tests build-bench
.DEFAULT_GOAL := all

all: deps
	@$(MAKE) --no-print-directory build-all

deps:
	@sh scripts/deps.sh

test: deps
	@$(MAKE) --no-print-directory build-all build-tests
	@sh scripts/run_tests.sh $(TESTS)

run: deps
	@$(MAKE) --no-print-directory build-all
	@sh scripts/run.sh

bench: deps
	@sh scripts/deps.sh libopenblas-dev
	@$(MAKE) --no-print-directory build-all build-bench
	@for b in $(BENCHES); do echo "== $$b"; $$b || exit 1; done
	@$(if $(filter 1,$(MPI)),echo "== scripts/bench_mpi.sh"; sh scripts/bench_mpi.sh,echo "(built without MPI: no 2-rank figures)")

build-all: $(LIB) $(TOOLS)
build-tests: $(TESTS)
build-bench: $(BENCHES)

$(LIB): $(LIB_OBJ)
	@mkdir -p $(@D)
	$(AR) rcs $@ $^

$(BUILD)/obj/%.o: src/%.c | $(LCM_H)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -c $< -o $@

$(BUILD)/gen/gaitsim_%.c $(BUILD)/gen/gaitsim_%.h: lcm/%.lcm
	@mkdir -p $(@D)
	lcm-gen -c --c-cpath $(BUILD)/gen --c-hpath $(BUILD)/gen $<

$(BUILD)/obj/gen_%.o: $(BUILD)/gen/%.c | $(LCM_H)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Wno-unused-parameter -c $< -o $@

$(BUILD)/%: tools/%.c $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< -o $@ $(LIB) $(LDLIBS)

$(BUILD)/tests/%: tests/%.c tests/gs_test.h $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< -o $@ $(LIB) $(LDLIBS)

$(BUILD)/bench/%: bench/%.c $(LIB)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $< -o $@ $(LIB) $(LDLIBS) $(BENCH_LDLIBS)

clean:
	rm -rf $(BUILD)

-include $(wildcard $(BUILD)/obj/*.d $(BUILD)/*.d $(BUILD)/tests/*.d $(BUILD)/bench/*.d)
