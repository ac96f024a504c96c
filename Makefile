# marcha offline build and test path.
#
# PlatformIO is the users' build (`pio run -e teensy31 -t upload`, `pio test -e native`); this
# Makefile builds the same sources with what Debian and PyPI give, for machines that cannot reach
# PlatformIO's registry (and for CI):
#   make test                 every C suite under test/test_*/ (offline Unity fallback), then pytest
#   make test UNITY_DIR=DIR   the same suites against a real Unity checkout (DIR = Unity/src)
#   make demo                 the main job (see README)
#   make m4                   cross-compile lib/ for the Teensy 3.1 (Cortex-M4, soft float)
#   make m4-tests             every C suite linked for the MK20DX256 (fails when one does not fit)
#   make gen                  regenerate the C constants, test vectors and the docs' cheap offline figures (seconds)
#   make doc-tables           the docs' measured tables: physics walks and optimizer runs (minutes)
#   make doc-figures          rewrite the docs' measured figures from the commands' current output
#   make physics-figures      the firmware-in-the-loop tables of docs/physics.md (SITL on the physics world:
#                             robustness set and limits by bisection; slow, cached in build/inloop/)
#   make bench-m4             on-target cost: instruction counts on an emulated Cortex-M4, memory,
#                             accuracy, PASS/FAIL per budget line (docs/performance.md)
#   make mem-m4               raw size / nm / -fstack-usage listings of the bench image
# Every target installs what it needs first (`make setup`: Debian packages when root, a venv).

SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
BUILD := build
NATIVE := $(BUILD)/native
M4 := $(BUILD)/m4

# Debian packages the offline path needs (tool -> package)
DEB_PKGS := gcc make gcc-arm-none-eabi libnewlib-arm-none-eabi binutils-arm-none-eabi \
            libegl1 libegl-mesa0 libgl1-mesa-dri
# (libegl1, libegl-mesa0, libgl1-mesa-dri: headless OpenGL through EGL for MuJoCo's offscreen
# renderer, the GIF of `marcha physics play`; MUJOCO_GL=egl)

# lib/<name>/ is portable C, built here; a board library (its library.json names a platform and a
# framework, e.g. lib/dynamixel_teensy: Teensy core, C++) is PlatformIO's alone and stays out of
# every rule below: no source, no -I, no header prerequisite
BOARD_LIB_DIRS := lib/dynamixel_teensy lib/sensors_teensy
LIB_DIRS := $(filter-out $(BOARD_LIB_DIRS),$(patsubst %/,%,$(wildcard lib/*/)))
LIB_SRCS := $(wildcard $(addsuffix /src/*.c,$(LIB_DIRS)))
LIB_INCS := $(addprefix -I,$(wildcard $(addsuffix /include,$(LIB_DIRS))))
# public headers (include/) and a library's private ones (src/*.h): a change to either rebuilds
LIB_HDRS := $(wildcard $(addsuffix /include/*.h,$(LIB_DIRS)) $(addsuffix /src/*.h,$(LIB_DIRS)))
SUITES := $(patsubst test/%/,%,$(wildcard test/test_*/))

ifeq ($(strip $(UNITY_DIR)),)
UNITY_SRC := test/unity_fallback/unity.c
UNITY_INC := -Itest/unity_fallback
UNITY_TAG := fallback
else
UNITY_SRC := $(UNITY_DIR)/unity.c
UNITY_INC := -I$(UNITY_DIR)
UNITY_TAG := real
endif

NATIVE_CFLAGS := -std=c11 -O2 -g -Wall -Wextra -Werror -Wdouble-promotion -Wshadow -Wno-unused-function \
                 $(LIB_INCS) -Itest
# Cortex-M4 as the Teensy 3.1 build: soft float (no FPU), -O2 like the Teensy core's default
M4_CC := arm-none-eabi-gcc
M4_CFLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=soft -O2 -std=c11 -ffunction-sections -fdata-sections \
             -Wall -Wextra -Werror -Wdouble-promotion -fstack-usage $(LIB_INCS)

.PHONY: all setup test test-c test-py demo drive gen doc-tables doc-figures physics-figures m4 clean
.SECONDEXPANSION:

all: test

# ---------------------------------------------------------------- set-up
$(BUILD)/.deb-deps:
	@mkdir -p $(BUILD)
	@missing=""; \
	for tool in gcc make arm-none-eabi-gcc; do command -v $$tool >/dev/null || missing=yes; done; \
	[ -f /usr/lib/arm-none-eabi/include/stdint.h ] || missing=yes; \
	/sbin/ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0' || missing=yes; \
	ls /usr/lib/*/dri/swrast_dri.so >/dev/null 2>&1 || missing=yes; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "setup: installing Debian packages: $(DEB_PKGS)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(DEB_PKGS) >/dev/null; \
	  else \
	    echo "setup: missing Debian packages; run: sudo apt-get install $(DEB_PKGS)" >&2; exit 1; \
	  fi; \
	fi
	@touch $@

$(VENV)/.installed: host/pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "setup: $(PYTHON) not found" >&2; exit 1; }
	@[ -x $(PY) ] || $(PYTHON) -m venv $(VENV)
	@echo "setup: installing the marcha Python package into $(VENV)"
	@$(PY) -m pip install -q --disable-pip-version-check -e 'host[test,bench,search]'
	@touch $@

setup: $(BUILD)/.deb-deps $(BUILD)/.deb-fuzz $(VENV)/.installed

# ---------------------------------------------------------------- native C suites
# unity.c is built once per Unity; a real Unity's unity.c is third-party code, so its warnings do
# not fail the build (-Werror stays on for the fallback, which is ours)
UNITY_OBJ := $(NATIVE)/unity-$(UNITY_TAG).o
ifeq ($(UNITY_TAG),real)
UNITY_CFLAGS := $(filter-out -Werror,$(NATIVE_CFLAGS))
else
UNITY_CFLAGS := $(NATIVE_CFLAGS)
endif
$(UNITY_OBJ): $(UNITY_SRC) $(wildcard $(dir $(UNITY_SRC))*.h) | $(BUILD)/.deb-deps
	@mkdir -p $(dir $@)
	$(CC) $(UNITY_CFLAGS) $(UNITY_INC) -c $(UNITY_SRC) -o $@

$(NATIVE)/$(UNITY_TAG)/%: test/%/*.c $(LIB_SRCS) $(LIB_HDRS) $(wildcard test/vectors/*.h) $(wildcard test/*.h) $$(wildcard test/$$*/*.h) $(UNITY_OBJ) | $(BUILD)/.deb-deps
	@mkdir -p $(dir $@)
	$(CC) $(NATIVE_CFLAGS) $(UNITY_INC) -o $@ $(wildcard test/$*/*.c) $(LIB_SRCS) $(UNITY_OBJ)

SUITE_BINS := $(addprefix $(NATIVE)/$(UNITY_TAG)/,$(SUITES))

test-c: $(SUITE_BINS)

test: setup $(SUITE_BINS)
	@$(PY) test/run_all.py --c-suites $(SUITE_BINS) --pytest host/tests

test-py: setup
	@$(PY) test/run_all.py --pytest host/tests

# ---------------------------------------------------------------- Cortex-M4 cross build of lib/
M4_OBJS := $(patsubst %.c,$(M4)/%.o,$(LIB_SRCS))
$(M4)/%.o: %.c $(LIB_HDRS) | $(BUILD)/.deb-deps
	@mkdir -p $(dir $@)
	$(M4_CC) $(M4_CFLAGS) -c $< -o $@

m4: $(M4_OBJS)
	@arm-none-eabi-size -t $(M4_OBJS) | tail -n 1

# ---------------------------------------------------------------- the C suites for the Cortex-M4 (issue 16)
# Every suite cross-compiled and linked for the MK20DX256 (test/bench_m4/mk20dx256.ld: 256 KB
# flash, 64 KB RAM; start-up test/m4_target/startup.c; newlib-nano + nosys) with the offline Unity
# and MARCHA_TEST_TARGET (target-sized vector sets): a suite that does not fit fails its link.
# host/tests/test_m4_suites.py runs this under `make test` and checks the sizes against the
# budgets it states (room for the Teensy core and the stack).
M4T := $(BUILD)/m4_tests
M4T_CFLAGS := $(filter-out -fstack-usage,$(M4_CFLAGS)) -DMARCHA_TEST_TARGET -Itest -Itest/unity_fallback
M4T_LDFLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=soft -nostartfiles --specs=nano.specs --specs=nosys.specs \
               -Wl,--gc-sections -Wl,-T,test/bench_m4/mk20dx256.ld -Wl,--defsym=end=_ebss
M4T_LIB_OBJS := $(patsubst %.c,$(M4T)/obj/%.o,$(LIB_SRCS) test/unity_fallback/unity.c test/m4_target/startup.c)
$(M4T)/obj/%.o: %.c $(LIB_HDRS) $(wildcard test/vectors/*.h) $(wildcard test/*.h test/*/*.h) test/unity_fallback/unity.h | $(BUILD)/.deb-deps
	@mkdir -p $(dir $@)
	@$(M4_CC) $(M4T_CFLAGS) -c $< -o $@
m4t_suite_objs = $(patsubst %.c,$(M4T)/obj/%.o,$(wildcard test/$(1)/*.c))
.SECONDARY: $(M4T_LIB_OBJS) $(foreach s,$(SUITES),$(call m4t_suite_objs,$(s)))
$(M4T)/%.elf: $$(call m4t_suite_objs,$$*) $(M4T_LIB_OBJS) test/bench_m4/mk20dx256.ld
	@mkdir -p $(dir $@)
	@$(M4_CC) $(M4T_LDFLAGS) -o $@ $(filter %.o,$^)
M4T_ELFS := $(addprefix $(M4T)/,$(addsuffix .elf,$(SUITES)))
.PHONY: m4-tests
m4-tests: $(M4T_ELFS)
	@arm-none-eabi-size $(M4T_ELFS)

# ---------------------------------------------------------------- bench-m4 / mem-m4 (issue 8)
# The planner's on-target cost: lib/ + test/bench_m4/ cross-compiled with the M4 flags above,
# linked for the MK20DX256 (newlib-nano, as the Teensy core), run in Unicorn by
# host/marcha/bench/m4.py, which counts instructions, checks the native twin's outputs, runs the
# firmware itself on the emulated chip and prints PASS/FAIL per budget line (exit 2 when the harness
# is broken, 1 when a budget line of a shipped configuration fails).
BENCH_M4 := $(BUILD)/bench_m4
# the SITL's sensor room (lib/sensor_sim) is no part of the firmware: it is the bench board's plant in the
# closed-loop walk (test/bench_m4/bench_fw.c), its cycles left out of the firmware's and its functions out of
# the static stack walk's pointer targets (host/marcha/bench/memory.py), as lib/dxl_sim's servos are
BENCH_M4_SRCS := $(filter-out test/bench_m4/bench_native.c,$(wildcard test/bench_m4/*.c)) $(LIB_SRCS) firmware/marcha_fw.c
BENCH_M4_OBJS := $(patsubst %.c,$(BENCH_M4)/obj/%.o,$(BENCH_M4_SRCS))
BENCH_M4_LDFLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=soft -nostartfiles --specs=nano.specs \
                    -Wl,--gc-sections -Wl,-T,test/bench_m4/mk20dx256.ld -Wl,-Map,$(BENCH_M4)/bench.map

$(BENCH_M4)/obj/%.o: %.c $(LIB_HDRS) $(wildcard test/bench_m4/*.h) $(wildcard test/vectors/*.h) $(wildcard firmware/*.h) | $(BUILD)/.deb-deps
	@mkdir -p $(dir $@)
	@$(M4_CC) $(M4_CFLAGS) -fcallgraph-info=su -Itest -Itest/bench_m4 -Ifirmware -c $< -o $@

$(BENCH_M4)/bench.elf: $(BENCH_M4_OBJS) test/bench_m4/mk20dx256.ld
	@$(M4_CC) $(BENCH_M4_LDFLAGS) -o $@ $(BENCH_M4_OBJS)

$(BENCH_M4)/bench_native: $(wildcard test/bench_m4/*.c test/bench_m4/*.h) $(LIB_SRCS) firmware/marcha_fw.c $(wildcard firmware/*.h) $(LIB_HDRS) $(wildcard test/vectors/*.h) | $(BUILD)/.deb-deps
	@mkdir -p $(dir $@)
	@$(CC) $(NATIVE_CFLAGS) -Itest/bench_m4 -Ifirmware -o $@ $(filter-out test/bench_m4/startup.c,$(wildcard test/bench_m4/*.c)) $(LIB_SRCS) firmware/marcha_fw.c

# (setup installs host[test,bench]: unicorn and pyelftools from PyPI)
bench-m4: setup $(BENCH_M4)/bench.elf $(BENCH_M4)/bench_native
	@$(PY) -m marcha.bench.m4 --elf $(BENCH_M4)/bench.elf --native $(BENCH_M4)/bench_native \
	  --map $(BENCH_M4)/bench.map --obj-dir $(BENCH_M4)/obj --json $(BENCH_M4)/figures.json
	@$(PY) -m marcha.bench.app_m4 --elf $(BENCH_M4)/bench.elf --json $(BENCH_M4)/app_figures.json

mem-m4: setup $(BENCH_M4)/bench.elf
	@arm-none-eabi-size -A $(BENCH_M4)/bench.elf
	@arm-none-eabi-nm --size-sort -S -r $(BENCH_M4)/bench.elf | head -n 25
	@sort -t$$'\t' -k2 -n -r $$(find $(BENCH_M4)/obj -name '*.su') | head -n 15

# the state estimate's cost at one servo tick (test/bench_m4/bench_sense.c) on the same image
bench-sense: setup $(BENCH_M4)/bench.elf
	@$(PY) -m marcha.bench.sense_m4 --elf $(BENCH_M4)/bench.elf --json $(BENCH_M4)/sense_figures.json

# the commanded walk on the same image (WALK at every step; marcha.bench.walk_m4): apart from bench-m4
# while it misses its budget lines (docs/performance.md); exit 1 on a FAIL
bench-walk: setup $(BENCH_M4)/bench.elf
	@$(PY) -m marcha.bench.walk_m4 --elf $(BENCH_M4)/bench.elf --map $(BENCH_M4)/bench.map --json $(BENCH_M4)/walk_figures.json

.PHONY: bench-m4 mem-m4 bench-sense bench-walk

# ---------------------------------------------------------------- Dynamixel bus figures and fuzzing
# make bench-dxl                  bus time per 100 Hz tick on the simulated AX-18A bus (docs/dynamixel.md)
# make fuzz-dxl FUZZ_SECONDS=60   libFuzzer on the status parser and the driver's receive path
FUZZ_SECONDS ?= 60
FUZZ := $(BUILD)/fuzz
DXL_LIB_SRCS := $(wildcard lib/dynamixel/src/*.c)

DXL_SIM_SRCS := $(wildcard lib/dxl_sim/src/*.c)
$(BUILD)/bench_dxl: test/bench_dxl/bench_dxl.c $(DXL_LIB_SRCS) $(DXL_SIM_SRCS) $(wildcard lib/dynamixel/include/*.h lib/dxl_sim/include/*.h lib/dxl_sim/src/*.h) | $(BUILD)/.deb-deps
	$(CC) $(NATIVE_CFLAGS) -o $@ $< $(DXL_LIB_SRCS) $(DXL_SIM_SRCS)

bench-dxl: $(BUILD)/bench_dxl
	@$(BUILD)/bench_dxl

# clang with libFuzzer for the fuzz targets (make setup installs it, CI runs the fuzzers briefly).
# Debian: clang (clang-14 on Debian 12); libFuzzer's runtime (libclang_rt.fuzzer) is in
# libclang-rt-<N>-dev, only a Recommends of clang: installed as well when the probe cannot link
FUZZ_DEB_PKGS := clang
$(BUILD)/.deb-fuzz:
	@mkdir -p $(BUILD)
	@probe() { echo 'int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }' | \
	  clang -x c -fsanitize=fuzzer,address,undefined -o $(BUILD)/.fuzz-probe - >/dev/null 2>&1; }; \
	if ! command -v clang >/dev/null || ! probe; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "setup: installing Debian packages: $(FUZZ_DEB_PKGS) (libFuzzer)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(FUZZ_DEB_PKGS) >/dev/null; \
	    probe || { rt=libclang-rt-$$(clang -dumpversion | cut -d. -f1)-dev; echo "setup: installing $$rt (libFuzzer runtime)"; \
	      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$rt >/dev/null; }; \
	    probe || { echo "setup: clang cannot link -fsanitize=fuzzer" >&2; exit 1; }; \
	  else echo "setup: needs clang with libFuzzer; run: sudo apt-get install $(FUZZ_DEB_PKGS)" >&2; exit 1; fi; \
	fi
	@rm -f $(BUILD)/.fuzz-probe
	@touch $@

$(FUZZ)/fuzz_dxl_status: test/fuzz/fuzz_dxl_status.c $(DXL_LIB_SRCS) $(wildcard lib/dynamixel/include/*.h) $(BUILD)/.deb-fuzz
	@mkdir -p $(FUZZ)
	clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
	  -Ilib/dynamixel/include -Ilib/robot_model/include -o $@ $< $(DXL_LIB_SRCS)

fuzz-dxl: $(FUZZ)/fuzz_dxl_status
	@mkdir -p $(FUZZ)/corpus_dxl
	$(FUZZ)/fuzz_dxl_status -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 -artifact_prefix=$(FUZZ)/ \
	  $(FUZZ)/corpus_dxl test/fuzz/corpus_dxl

# make fuzz-seeds: rewrite the committed seed corpora test/fuzz/corpus_{link,app,dxl} (test/fuzz/make_seeds.c)
fuzz-seeds: test/fuzz/make_seeds.c $(LIB_SRCS) $(LIB_HDRS) test/vectors/host_link_vectors.h | $(BUILD)/.deb-deps
	@mkdir -p $(BUILD) test/fuzz/corpus_link test/fuzz/corpus_app test/fuzz/corpus_dxl
	$(CC) $(NATIVE_CFLAGS) -o $(BUILD)/make_seeds $< $(wildcard lib/host_link/src/*.c lib/dynamixel/src/*.c)
	$(BUILD)/make_seeds

# make fuzz-ci: each fuzzer for FUZZ_CI_SECONDS (default 5) from its seeds, a bounded share of CI (.ci/run)
FUZZ_CI_SECONDS ?= 5
# the app fuzzer with its strict checks (see make fuzz-app below)
FUZZ_APP_STRICT ?= 1
FUZZ_APP_BIN := $(FUZZ)/fuzz_app$(if $(filter 1,$(FUZZ_APP_STRICT)),_strict)
fuzz-ci: $(FUZZ)/fuzz_dxl_status $(FUZZ)/fuzz_host_link $(FUZZ_APP_BIN)
	@mkdir -p $(FUZZ)/ci_dxl $(FUZZ)/ci_link $(FUZZ)/ci_app
	$(FUZZ)/fuzz_dxl_status -max_total_time=$(FUZZ_CI_SECONDS) -print_final_stats=1 -artifact_prefix=$(FUZZ)/ $(FUZZ)/ci_dxl test/fuzz/corpus_dxl
	$(FUZZ)/fuzz_host_link -max_total_time=$(FUZZ_CI_SECONDS) -max_len=$(FUZZ_LINK_MAX_LEN) -print_final_stats=1 -artifact_prefix=$(FUZZ)/ $(FUZZ)/ci_link test/fuzz/corpus_link
	$(FUZZ_APP_BIN) -max_total_time=$(FUZZ_CI_SECONDS) -max_len=1024 -print_final_stats=1 -artifact_prefix=$(FUZZ)/ $(FUZZ)/ci_app test/fuzz/corpus_app

.PHONY: bench-dxl fuzz-dxl fuzz-seeds fuzz-ci

# ---------------------------------------------------------------- SITL and host link fuzzing (issue 6)
# make sitl                        build/native/marcha_sitl: lib/app on the simulated servo bus (docs/firmware.md)
# make sitl-walk                   a short walk in SITL driven from Python over the pty, with a summary
# make fuzz-link FUZZ_SECONDS=60   libFuzzer on the host link frame decoder and message unpacker
SITL_SRCS := $(wildcard firmware/sitl/*.c)
$(NATIVE)/marcha_sitl: $(SITL_SRCS) $(wildcard firmware/sitl/*.h) $(LIB_SRCS) $(LIB_HDRS) | $(BUILD)/.deb-deps
	@mkdir -p $(dir $@)
	$(CC) $(NATIVE_CFLAGS) -o $@ $(SITL_SRCS) $(LIB_SRCS)

sitl: $(NATIVE)/marcha_sitl

sitl-walk: setup $(NATIVE)/marcha_sitl
	$(PY) -m marcha.device.sitl walk

FUZZ_SECONDS ?= 60
FUZZ ?= $(BUILD)/fuzz
# -O2 (the sanitizers stay on): unrolls the CRC's bit loop, whose compares libFuzzer otherwise traces
# one by one; -max_len=1024: five wire frames of the largest size (HL_MAX_WIRE, 199 B), more than the
# largest seed (568 B); the decoder restarts at each delimiter, so longer inputs only repeat it
FUZZ_LINK_MAX_LEN := 1024
$(FUZZ)/fuzz_host_link: test/fuzz/fuzz_host_link.c $(wildcard lib/host_link/src/*.c lib/host_link/include/*.h) $(BUILD)/.deb-fuzz
	@mkdir -p $(FUZZ)
	clang -g -O2 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -Ilib/host_link/include \
	  -o $@ $< $(wildcard lib/host_link/src/*.c)

fuzz-link: $(FUZZ)/fuzz_host_link
	@mkdir -p $(FUZZ)/corpus_link
	$(FUZZ)/fuzz_host_link -max_total_time=$(FUZZ_SECONDS) -max_len=$(FUZZ_LINK_MAX_LEN) -print_final_stats=1 -artifact_prefix=$(FUZZ)/ \
	  $(FUZZ)/corpus_link test/fuzz/corpus_link

# make fuzz-app FUZZ_SECONDS=60   libFuzzer on app_poll (lib/app) fed host bytes, servos on lib/dxl_sim
# (test/fuzz/fuzz_app.c: goals within the joint limits, refused frames change nothing).
# FUZZ_APP_STRICT=1 (the default) also checks that a frame refused below the command level does not
# renew the link timer and that no refused frame drops the connection (the firmware before these
# fixes did both; FUZZ_APP_STRICT=0 leaves the two checks out)
FUZZ_APP_FLAGS := -DFUZZ_APP_CHECK_LINK_TIMER=$(FUZZ_APP_STRICT) -DFUZZ_APP_CHECK_SESSION=$(FUZZ_APP_STRICT)
# lib/app without the marcha planner (the target has its own), the bus stack, the link, the store;
# -O2 with the sanitizers on (fewer traced compares; test/fuzz/fuzz_app.c's header: its speed).
# Coverage and compare tracing on the firmware's code only: the simulated servos (lib/dxl_sim) and the
# harness are built with the sanitizers but without fuzzer instrumentation (they are the test
# plant, not the target; their traced compares were about a third of a run's time)
FUZZ_APP_SRCS := $(filter-out lib/app/src/app_planner_%.c,$(wildcard lib/app/src/*.c)) \
                 $(wildcard lib/dynamixel/src/*.c lib/host_link/src/*.c lib/param_store/src/*.c \
                 lib/sag_ff/src/*.c lib/robot_model/src/*.c lib/fixmath/src/*.c \
                 lib/estimator/src/*.c lib/soles/src/*.c lib/mpu6050/src/*.c lib/balance/src/*.c \
                 lib/gait_optimizer/src/ga_ik.c)
FUZZ_APP_PLANT := test/fuzz/fuzz_app.c $(wildcard lib/dxl_sim/src/*.c)
FUZZ_SAN := -g -O2 -std=c11 -fsanitize=address,undefined -fno-sanitize-recover=undefined
$(FUZZ_APP_BIN): $(FUZZ_APP_PLANT) $(FUZZ_APP_SRCS) $(LIB_HDRS) $(BUILD)/.deb-fuzz
	@rm -rf $@.o && mkdir -p $@.o
	cd $@.o && clang $(FUZZ_SAN) -fsanitize=fuzzer-no-link $(FUZZ_APP_FLAGS) $(addprefix -I$(CURDIR)/,$(LIB_INCS:-I%=%)) \
	  -c $(addprefix $(CURDIR)/,$(FUZZ_APP_SRCS))
	cd $@.o && clang $(FUZZ_SAN) $(FUZZ_APP_FLAGS) $(addprefix -I$(CURDIR)/,$(LIB_INCS:-I%=%)) \
	  -c $(addprefix $(CURDIR)/,$(FUZZ_APP_PLANT))
	clang $(FUZZ_SAN) -fsanitize=fuzzer -o $@ $@.o/*.o

# the same target run natively on given files (gcc, no libFuzzer; every invariant of the strict
# build): host/tests/test_fuzz_seeds.py replays the committed seeds with it (make build/native/fuzz_app_replay)
$(BUILD)/native/fuzz_app_replay: test/fuzz/replay_app.c $(FUZZ_APP_PLANT) $(FUZZ_APP_SRCS) $(LIB_HDRS) | $(BUILD)/.deb-deps
	@mkdir -p $(dir $@)
	$(CC) -O1 -g -std=c11 -DFUZZ_APP_CHECK_LINK_TIMER=1 -DFUZZ_APP_CHECK_SESSION=1 $(LIB_INCS) -Itest/fuzz -o $@ \
	  test/fuzz/replay_app.c $(FUZZ_APP_SRCS) $(wildcard lib/dxl_sim/src/*.c)

fuzz-app: $(FUZZ_APP_BIN)
	@mkdir -p $(FUZZ)/corpus_app
	$< -max_total_time=$(FUZZ_SECONDS) -max_len=1024 -print_final_stats=1 -artifact_prefix=$(FUZZ)/ \
	  $(FUZZ)/corpus_app test/fuzz/corpus_app

# make firmware-m4: the firmware sources that need no Teensy core (firmware/*.c) with lib/, compiled
# and linked for the Cortex-M4 (soft float) with a do-nothing board (test/firmware_m4): size figures
FW_C_SRCS := $(wildcard firmware/*.c)
FW_M4 := $(BUILD)/firmware-m4
$(FW_M4)/marcha_fw.elf: $(FW_C_SRCS) test/firmware_m4/board_stub.c $(LIB_SRCS) $(LIB_HDRS) $(wildcard firmware/*.h) | $(BUILD)/.deb-deps
	@mkdir -p $(FW_M4)
	$(M4_CC) $(filter-out -fstack-usage,$(M4_CFLAGS)) -Ifirmware -Wl,--gc-sections --specs=nano.specs --specs=nosys.specs \
	  -o $@ $(FW_C_SRCS) test/firmware_m4/board_stub.c $(LIB_SRCS)

firmware-m4: $(FW_M4)/marcha_fw.elf
	@arm-none-eabi-size $<

# make soak: the firmware (SITL, --speed 0, model clock) walking continuously for an hour of its time
# (200-step walks back to back) while the host reconnects every 180 s; prints the figures and fails
# on a lost record, a fault or memory drift (marcha soak, docs/testing.md "Soak"). SOAK_SECONDS=3600
SOAK_SECONDS ?= 3600
soak: $(NATIVE)/marcha_sitl $(VENV)/.installed
	$(VENV)/bin/marcha soak --sim-seconds $(SOAK_SECONDS)

.PHONY: sitl sitl-walk fuzz-link fuzz-app firmware-m4 soak

# ---------------------------------------------------------------- main job and generators
# make drive: the 60 s commanded walk of host/examples/drive.txt with the firmware in the loop (the SITL on
# the physics world): its figures, out/drive/path.png (the torso's path, its yaw against the planned pivots)
drive: setup $(NATIVE)/marcha_sitl
	@mkdir -p out/drive
	$(VENV)/bin/marcha drive --script host/examples/drive.txt --plot out/drive/path.png --json out/drive/figures.json

demo: setup
	$(VENV)/bin/marcha pose
	$(MAKE) -s sitl-walk
	MARCHA_SITL_EEPROM=$(NATIVE)/demo_eeprom.bin $(VENV)/bin/marcha demo --out out/demo --steps 4 --physics
	$(VENV)/bin/marcha physics play host/examples/default.toml --out out/demo/physics

# what the build needs, in seconds: C constants, tables, the host-link codec, test vectors, the example
# parameter file and the docs' cheap offline figures
gen: setup
	$(PY) -m marcha.codegen

# the measured doc tables: physics walks and optimizer experiments re-run (minutes; marcha.codegen.doc_tables,
# DOC_TABLE=NAME for one of them); `make test` checks them within their stated tolerances
doc-tables: setup
	$(PY) -m marcha.codegen.doc_tables $(if $(DOC_TABLE),--only $(DOC_TABLE))

# the docs' measured figures (make bench-m4, make firmware-m4, SITL walk, demo, bench-dxl): rewrite
# them from the current output; `make test` checks them (host/tests/test_doc_figures.py)
doc-figures: setup
	$(PY) -m marcha.codegen.docs --measured

# the firmware-in-the-loop tables of docs/physics.md: the SITL in lockstep on the physics world, the
# robustness set and `marcha physics limits` on the defaults (about 15 min on 2 cores; the limits'
# trials are cached in build/inloop/, so an interrupted run resumes)
physics-figures: setup sitl
	$(PY) -m marcha.codegen.inloop_doc

clean:
	rm -rf $(BUILD)
