# Shoal — one non-recursive GNU make; everything is built out of tree in build/.
#   make          build build/shoal, build/shoald and the engine library
#   make run      install missing packages, build, start shoald (demo mission, ./shoal.db)
#   make test     install missing packages, build with ASan+UBSan, run the test suite
#                 and the browser tests (tests/e2e: Chromium against a real shoald)
#   make e2e      the browser tests alone
#   make valgrind run the test suite under valgrind (plain build)
#   make bench    benchmarks of bench/ (ending with the rehearsals: make rehearsals)
#   make soak     the 5-minute soak of shoald (SOAK_SECONDS=300)
#   make install  install under PREFIX=/opt/shoal (deploy/ expects that layout)
#   make fuzz     libFuzzer on the input parsers [FUZZ_TIME=600] [FUZZ_TARGETS="mission nmea …"]
#   make clean

CC      ?= cc
BUILD   := build
WARN    := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes \
           -Wpointer-arith -Wformat=2
STD     := -std=c11 -D_DEFAULT_SOURCE
PKG_CFLAGS := $(shell pkg-config --cflags jansson libmicrohttpd sqlite3 libwebsockets 2>/dev/null)
PKG_LIBS   := $(shell pkg-config --libs jansson 2>/dev/null)
SRV_LIBS   := $(shell pkg-config --libs libmicrohttpd sqlite3 libwebsockets 2>/dev/null)
CHECK_LIBS := $(shell pkg-config --libs check 2>/dev/null)
# OpenMPI (deploy/install-deps.sh installs it) for `shoal montecarlo` under mpirun; its
# headers as system headers, so that our warnings stay about our code. Without it,
# cli/mcmpi.c builds its one-process side and shoal refuses to run under mpirun.
MPI_LIBS   := $(shell pkg-config --libs ompi-c 2>/dev/null)
MPI_CFLAGS := $(if $(MPI_LIBS),-DSHOAL_MPI $(patsubst -I%,-isystem %,$(shell pkg-config --cflags ompi-c)))
# link-time optimisation across the engine's modules (issue 24): the same results (no
# fast-math, no contraction, and the hot modules' own flags below are kept per function),
# 3-4 % less CPU for a six-vehicle group run; gcc-ar indexes the LTO objects'
# symbols in the static libraries
CFLAGS  ?= -O2 -g -flto=auto
AR      := gcc-ar
ALL_CFLAGS := $(STD) $(WARN) $(CFLAGS) $(PKG_CFLAGS) -MMD -MP
SAN     := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
SAN_CFLAGS := $(STD) $(WARN) -O1 -g $(SAN) $(PKG_CFLAGS) -MMD -MP
LDLIBS  := $(PKG_LIBS) -lm -pthread -lsqlite3

# Each folder is its own unit, and the includes only point one way (tests/layout.sh
# checks it in `make test`):
#   engine/   the deterministic library: physics, planners, group runs, and the formats
#             that are pure text <-> structure (mission, vehicle files, exports, reports)
#   runtime/  what both programs need around the engine: threads, the clock, data files
#   db/       the SQLite store            (engine)
#   server/   shoald alone                (engine, runtime, db)
#   cli/      the `shoal` tool            (engine, runtime)
ENGINE_SRC  := $(wildcard engine/*.c)
RUNTIME_SRC := $(wildcard runtime/*.c)
DB_SRC      := $(wildcard db/*.c)
SERVER_SRC  := $(wildcard server/*.c)
CLI_SRC     := $(wildcard cli/*.c)
# the suites mirror the folders; tests/fuzz/fuzz_main.c is libFuzzer's side alone
TEST_SRC    := $(wildcard tests/*.c tests/engine/*.c tests/runtime/*.c tests/db/*.c tests/server/*.c tests/cli/*.c) \
               tests/fuzz/test_fuzz.c tests/fuzz/targets.c
BENCH_SRC   := $(wildcard bench/*.c)

obj = $(1:%.c=$(BUILD)/obj/%.o)
san = $(1:%.c=$(BUILD)/san/%.o)
ENGINE_OBJ     := $(call obj,$(ENGINE_SRC))
ENGINE_SAN_OBJ := $(call san,$(ENGINE_SRC))
RUNTIME_LIB    := $(BUILD)/libshoal_runtime.a
DB_LIB         := $(BUILD)/libshoal_db.a
# the suites call the server's pure modules directly (the rest is tested through shoald)
TEST_SERVER    := server/relay.c server/auth.c server/mavlink.c
TEST_SAN_OBJ   := $(call san,$(TEST_SRC) $(RUNTIME_SRC) $(DB_SRC) $(TEST_SERVER))
TEST_OBJ       := $(call obj,$(TEST_SRC) $(TEST_SERVER))

.PHONY: all run test e2e e2e-run valgrind valgrind-server bench fuzz deps web clean
all: $(BUILD)/shoal $(BUILD)/shoald $(BUILD)/libshoal_engine.a

deps:
	@bash deploy/install-deps.sh

# The operator post's libraries, from node_modules (deploy/install-deps.sh: npm ci) into
# web/vendor/, which shoald serves with the rest of web/.
WEB_VENDOR := web/vendor
web: $(WEB_VENDOR)/.stamp
# a fresh clone has no node_modules: npm ci first (as deploy/install-deps.sh does), or
# say what is missing; npm writes node_modules/.package-lock.json after the install
node_modules/.package-lock.json: package-lock.json
	@command -v npm >/dev/null 2>&1 || { echo "make web: npm is not installed; run deploy/install-deps.sh (Node.js, npm and the pinned front-end libraries)" >&2; exit 1; }
	npm ci --no-audit --no-fund --loglevel=error || { echo "make web: npm ci failed (offline?): the libraries come from the npm registry at the versions package-lock.json pins; run deploy/install-deps.sh where the registry is reachable" >&2; exit 1; }
$(WEB_VENDOR)/.stamp: package-lock.json node_modules/.package-lock.json web/tools/land.mjs
	@mkdir -p $(WEB_VENDOR)/images
	cp node_modules/leaflet/dist/leaflet.js node_modules/leaflet/dist/leaflet.css $(WEB_VENDOR)/
	cp node_modules/leaflet/dist/images/*.png $(WEB_VENDOR)/images/
	cp node_modules/@geoman-io/leaflet-geoman-free/dist/leaflet-geoman.js node_modules/@geoman-io/leaflet-geoman-free/dist/leaflet-geoman.css $(WEB_VENDOR)/
	cp node_modules/uplot/dist/uPlot.iife.min.js node_modules/uplot/dist/uPlot.min.css $(WEB_VENDOR)/
	cp node_modules/@tmcw/togeojson/dist/togeojson.umd.js $(WEB_VENDOR)/
	node web/tools/land.mjs $(WEB_VENDOR)/land
	@touch $@

$(BUILD)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(BUILD)/san/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(SAN_CFLAGS) -c $< -o $@

$(BUILD)/obj/cli/mcmpi.o: ALL_CFLAGS += $(MPI_CFLAGS)
$(BUILD)/san/cli/mcmpi.o: SAN_CFLAGS += $(MPI_CFLAGS)
# The engine's hot modules below are built for the x86-64-v3 level (AVX2, FMA, BMI2)
# where the build machine has it (the loader lists the levels it supports): VEX
# three-operand code, about 5 % less CPU for holes-20km2 with six vehicles. The results
# are the same: ISO C mode contracts no a·b + c into a fused multiply-add and these
# modules are not vectorised (objdump shows no vfmadd in them; GCC 12's SLP vectorizer
# does fuse in -O2 code, coverage.c's rotations, which is why the rest of the tree
# keeps the baseline). The binaries then need such a CPU: `make HOT_ARCH=` builds for
# any x86-64.
ifeq ($(origin HOT_ARCH),undefined)
HOT_ARCH := $(shell /lib64/ld-linux-x86-64.so.2 --help 2>/dev/null | grep -q 'x86-64-v3 .supported' && echo -march=x86-64-v3)
endif
# the vehicle step is the engine's inner loop (issue 24): -O3 unrolls and inlines it,
# -fno-math-errno lets sqrt be one instruction; none of it changes a result (no
# fast-math, no contraction: the same IEEE operations in the same order). Not
# vectorised: the right-hand side writes its derivatives one double at a time and the
# RK4 sums read them two at a time, a load the store buffer cannot forward (a stall of
# tens of cycles each; remus100 383 -> 333 ns per step without it)
$(BUILD)/obj/engine/vehicle.o: ALL_CFLAGS += -O3 -fno-math-errno -fno-tree-vectorize $(HOT_ARCH)
# the rest of a group step (guidance, control, navigation, sensing, the threat
# identifier, the keep-outs and the links) likewise: the same operations, about 2 %
# less CPU for holes-20km2 (tlog.c, which reads errno, is not among them)
GROUP_HOT := group group_step group_link sensors sonar nav rng guidance control fuzzy threat poly keepout env
$(patsubst %,$(BUILD)/obj/engine/%.o,$(GROUP_HOT)): ALL_CFLAGS += -O3 -fno-math-errno -fno-tree-vectorize $(HOT_ARCH)

$(BUILD)/libshoal_engine.a: $(ENGINE_OBJ)
	$(AR) rcs $@ $^
$(RUNTIME_LIB): $(call obj,$(RUNTIME_SRC))
	$(AR) rcs $@ $^
$(DB_LIB): $(call obj,$(DB_SRC))
	$(AR) rcs $@ $^

# static libraries last, each after those that use it
$(BUILD)/shoald: $(call obj,$(SERVER_SRC)) $(DB_LIB) $(RUNTIME_LIB) $(BUILD)/libshoal_engine.a
	$(CC) $(CFLAGS) -o $@ $^ $(SRV_LIBS) $(LDLIBS)

# the server as the integration tests run it: with the sanitizers
$(BUILD)/shoald_san: $(call san,$(SERVER_SRC) $(DB_SRC) $(RUNTIME_SRC)) $(ENGINE_SAN_OBJ)
	$(CC) $(SAN) -o $@ $^ $(SRV_LIBS) $(LDLIBS)

$(BUILD)/shoal: $(call obj,$(CLI_SRC)) $(RUNTIME_LIB) $(BUILD)/libshoal_engine.a
	$(CC) $(CFLAGS) -o $@ $^ $(MPI_LIBS) $(LDLIBS)

# The test binary is built with the sanitizers; build/shoal (plain) is what the CLI
# tests run, as users run it.
$(BUILD)/test_shoal_san: $(TEST_SAN_OBJ) $(ENGINE_SAN_OBJ)
	$(CC) $(SAN) -o $@ $^ $(CHECK_LIBS) $(LDLIBS)

$(BUILD)/test_shoal: $(TEST_OBJ) $(DB_LIB) $(RUNTIME_LIB) $(BUILD)/libshoal_engine.a
	$(CC) $(CFLAGS) -o $@ $^ $(CHECK_LIBS) $(LDLIBS)

$(BUILD)/bench_shoal: $(BENCH_SRC:%.c=$(BUILD)/obj/%.o) $(BUILD)/libshoal_engine.a
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)

$(BUILD)/bench_server: $(BUILD)/obj/bench/server/bench_server.o
	$(CC) -o $@ $^

# MAVLink frames through shoald's UDP listener (bench/server/bench_mavlink.c)
$(BUILD)/bench_mavlink: $(BUILD)/obj/bench/server/bench_mavlink.o $(BUILD)/obj/server/mavlink.o $(BUILD)/obj/server/auth.o $(BUILD)/libshoal_engine.a
	$(CC) -o $@ $^ -pthread

# make install [PREFIX=/opt/shoal] [DESTDIR=]: the layout shoald finds its files in by
# itself, beside its bin/ (web/, migrations/, engine/vehicles, engine/fuzzy, the demo
# missions); deploy/ (systemd unit, Dockerfile) assumes PREFIX=/opt/shoal.
PREFIX ?= /opt/shoal
INSTALL_DIR = $(DESTDIR)$(PREFIX)
.PHONY: install
install: all web
	install -d $(INSTALL_DIR)/bin $(INSTALL_DIR)/web $(INSTALL_DIR)/migrations $(INSTALL_DIR)/engine/vehicles \
	  $(INSTALL_DIR)/engine/fuzzy $(INSTALL_DIR)/examples/missions
	install -m 755 $(BUILD)/shoald $(BUILD)/shoal deploy/shoal-backup.sh $(INSTALL_DIR)/bin/
	cp -R web/index.html web/report.html web/css web/js $(WEB_VENDOR) $(INSTALL_DIR)/web/
	rm -f $(INSTALL_DIR)/web/vendor/.stamp
	install -m 644 migrations/*.sql $(INSTALL_DIR)/migrations/
	install -m 644 engine/vehicles/*.json $(INSTALL_DIR)/engine/vehicles/
	install -m 644 engine/fuzzy/*.fz $(INSTALL_DIR)/engine/fuzzy/
	install -m 644 examples/missions/*.json $(INSTALL_DIR)/examples/missions/

# The main job: the server on ./shoal.db (the demo mission loaded on first start);
# the command-line demo is examples/demo.sh.
SHOAL_DB ?= shoal.db
run: deps
	@$(MAKE) --no-print-directory all web
	@exec $(BUILD)/shoald --db $(SHOAL_DB)

test: deps
	@bash tests/layout.sh
	@$(MAKE) --no-print-directory all web $(BUILD)/test_shoal_san $(BUILD)/shoald_san
	@SHOAL_BIN=$(BUILD)/shoal SHOALD_BIN=$(BUILD)/shoald_san SHOAL_VEHICLE_DIR=engine/vehicles $(BUILD)/test_shoal_san
	@# a fused multiply-add anywhere in shoal or shoald would round differently (HOT_ARCH)
	@! objdump -d $(BUILD)/shoal $(BUILD)/shoald | grep -qE 'vf(n?)m(add|sub)' || \
	  { echo "make test: fused multiply-adds in build/shoal or build/shoald: their results would differ"; exit 1; }
	@$(MAKE) --no-print-directory e2e-run

# screenshots land in build/test-output/e2e/
e2e: deps
	@$(MAKE) --no-print-directory all web $(BUILD)/shoald_san
	@$(MAKE) --no-print-directory e2e-run
e2e-run:
	@E2E_OUT=$(BUILD)/test-output/e2e SHOALD_BIN=$(BUILD)/shoald_san SHOAL_BIN=$(BUILD)/shoal node --test --test-reporter=spec tests/e2e/
# make e2e-bench: the operator post in Chromium against the optimised shoald
# (bench/replay.mjs): a long 6-vehicle run's replay opened, the time to its first view
# and to the whole track, and the long tasks meanwhile, with a performance trace in
# build/bench/ (targets: < 2 s, no task over 200 ms; timings never go in the tests)
.PHONY: e2e-bench
e2e-bench:
	@$(MAKE) --no-print-directory all web
	@node bench/replay.mjs

valgrind: deps
	@$(MAKE) --no-print-directory all $(BUILD)/test_shoal
	@CK_FORK=no SHOAL_BIN=$(BUILD)/shoal SHOAL_VEHICLE_DIR=engine/vehicles \
	  valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite --fair-sched=yes \
	  $(BUILD)/test_shoal

# shoald itself under valgrind through the server's integration tests (slow: ~30 min);
# any definite leak or memory error makes shoald exit 99 and its test fail
valgrind-server: deps
	@$(MAKE) --no-print-directory all $(BUILD)/test_shoal
	@rm -f $(BUILD)/vg-shoald.*.log
	@CK_RUN_SUITE=server CK_TIMEOUT_MULTIPLIER=10 SHOAL_TEST_SLACK=30 SHOAL_BIN=$(BUILD)/shoal SHOAL_VEHICLE_DIR=engine/vehicles \
	  SHOALD_BIN="valgrind -q --leak-check=full --errors-for-leak-kinds=definite --error-exitcode=99 --log-file=$(BUILD)/vg-shoald.%p.log $(BUILD)/shoald" \
	  $(BUILD)/test_shoal; rc=$$?; cat $(BUILD)/vg-shoald.*.log; exit $$rc

bench: deps
	@$(MAKE) --no-print-directory all $(BUILD)/bench_shoal $(BUILD)/bench_server $(BUILD)/bench_mavlink
	@SHOAL_VEHICLE_DIR=engine/vehicles $(BUILD)/bench_shoal
	@$(BUILD)/bench_server
	@$(BUILD)/bench_mavlink
	@node bench/rehearsals.mjs

# make rehearsals [REHEARSAL_RUNS=100] [REHEARSAL_MISSIONS=a,b]: issue 23's Monte Carlo of
# every example mission alone (bench/rehearsals.mjs; also the end of make bench)
.PHONY: rehearsals
rehearsals:
	@$(MAKE) --no-print-directory all
	@node bench/rehearsals.mjs

# make soak [SOAK_SECONDS=300]: wrk on the API and 200 websocket watchers against one
# shoald for the whole period, its memory sampled; non-zero exit when a bound is broken.
SOAK_SECONDS ?= 300
.PHONY: soak
soak: deps
	@$(MAKE) --no-print-directory all $(BUILD)/bench_server
	@$(BUILD)/bench_server --soak $(SOAK_SECONDS)
# Fuzzing (tests/fuzz/run.sh): each target built with clang's libFuzzer, ASan and UBSan
# into build/fuzz/fuzz_NAME, run for FUZZ_TIME seconds one after the other; what it finds
# goes to tests/fuzz/crashes/NAME/. FUZZ_MERGE=1 adds new coverage to the kept corpus.
FUZZ_CC      ?= clang
FUZZ_TIME    ?= 600
FUZZ_TARGETS ?= mission geojson nmea relay_json vfile fuzzy tlog mavlink
FUZZ_CFLAGS  := $(STD) $(WARN) -O1 -g -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer \
                -fno-sanitize-recover=all $(PKG_CFLAGS)
FUZZ_OBJ     := $(addprefix $(BUILD)/fuzz/obj/,$(ENGINE_SRC:%.c=%.o) server/relay.o server/mavlink.o server/auth.o tests/fuzz/targets.o)

$(BUILD)/fuzz/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -MMD -MP -c $< -o $@

$(BUILD)/fuzz/fuzz_%: tests/fuzz/fuzz_main.c $(FUZZ_OBJ)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=fuzzer -DFUZZ_TARGET=fuzz_$* -o $@ $^ $(LDLIBS)

fuzz: deps
	@$(MAKE) --no-print-directory $(FUZZ_TARGETS:%=$(BUILD)/fuzz/fuzz_%)
	@FUZZ_TIME=$(FUZZ_TIME) FUZZ_MERGE=$(FUZZ_MERGE) bash tests/fuzz/run.sh $(FUZZ_TARGETS)

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
