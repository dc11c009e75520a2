# fuzz/fuzz.mk - libFuzzer harnesses for every parser of outside input
# (docs/fuzzing.md); included by the Makefile.
#
#   make fuzz           each harness for FUZZ_SECONDS (default 120) s, two at a
#                       time with make -j2; logs in build/fuzz/logs/
#   make fuzz-ci        each for FUZZ_CI_SECONDS (default 20) s, two at a time;
#                       fails on any crash, leak, timeout, out-of-memory or
#                       sanitizer report
#   make fuzz-regress   every harness over its seeds and fuzz/regress/TARGET/*
#                       once, no fuzzing; fails on any report
#   make fuzz-build     only build the harnesses into build/fuzz/
#
# The project's C sources are built again with clang, AddressSanitizer,
# UndefinedBehaviorSanitizer and libFuzzer's coverage into build/fuzz/obj/;
# each harness links only what it needs (one C++ file: the GeographicLib
# shim, for the lookup-table harness's georeferenced regions).

FZ_CC   ?= clang
FZ_CXX  ?= clang++
FB      := $(B)/fuzz
FZ_SAN  := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FZ_CFLAGS := -std=c11 -O1 -g $(WARN) -Iinclude -Iplatform -Ifuzz -D_POSIX_C_SOURCE=200809L \
	-DRW_HAVE_CXX=0 $(FZ_SAN) -fsanitize=fuzzer-no-link
FZ_CXXFLAGS := -std=c++17 -O1 -g $(WARN) -Iinclude -Iplatform $(FZ_SAN) -fsanitize=fuzzer-no-link

FUZZ_TARGETS := config srt y4m lut modbus pnm mavlink
FUZZ_SECONDS ?= 120
FUZZ_CI_SECONDS ?= 20
FUZZ_RSS_MB ?= 2048
FUZZ_JOBS ?= 2
RW_DATA ?= tests/data

# What each harness links besides the core (src/*.c, as an archive).
FZ_NEED_config := platform/rw_cfgfile platform/rw_file
FZ_NEED_srt    := platform/rw_srt platform/rw_file
FZ_NEED_y4m    := platform/rw_y4m platform/rw_source platform/rw_v4l2
FZ_NEED_lut    := platform/rw_lutsetup platform/rw_lutbuild platform/rw_georip platform/rw_file \
	platform/rw_geo
FZ_NEED_modbus := platform/rw_mbserve
FZ_NEED_pnm    := platform/rw_pnm platform/rw_file
FZ_NEED_mavlink := platform/rw_mavlink platform/rw_tlog platform/rw_file
FZ_LIBS_lut    := -lGeographicLib
FZ_LIBS_mavlink := -lpthread
FZ_LIBS_modbus := -lmodbus

FZ_BINS  := $(patsubst %,$(FB)/fuzz_%,$(FUZZ_TARGETS))
FZ_CORE  := $(patsubst %.c,$(FB)/obj/%.o,$(CORE_SRC))

.PHONY: fuzz fuzz-ci fuzz-regress fuzz-build fuzz-seeds fuzz-deps \
	$(addprefix fuzz-run-,$(FUZZ_TARGETS)) $(addprefix fuzz-regress-,$(FUZZ_TARGETS))
.PRECIOUS: $(FB)/obj/%.o

$(FB)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(FZ_CC) $(FZ_CFLAGS) -MMD -MP -c $< -o $@

# the MAVLink decoder sees the headers mavgen generates (Makefile: MAVLINK_H)
$(FB)/obj/platform/rw_mavlink.o: FZ_CFLAGS += -isystem $(MAVGEN)
$(FB)/obj/platform/rw_mavlink.o: $(MAVLINK_H)

$(FB)/obj/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(FZ_CXX) $(FZ_CXXFLAGS) -MMD -MP -c $< -o $@

$(FB)/libcore.a: $(FZ_CORE)
	rm -f $@ && ar rcs $@ $^

define FZ_LINK
$(FB)/fuzz_$(1): $(FB)/obj/fuzz/fuzz_$(1).o $(FB)/obj/fuzz/fuzz_common.o \
		$(patsubst %,$(FB)/obj/%.o,$(FZ_NEED_$(1))) $(FB)/libcore.a
	$$(FZ_CXX) $$(FZ_SAN) -fsanitize=fuzzer -o $$@ $$^ $$(FZ_LIBS_$(1)) -lm
endef
$(foreach t,$(FUZZ_TARGETS),$(eval $(call FZ_LINK,$(t))))

fuzz-deps:
	@command -v $(FZ_CC) >/dev/null && [ -n "$$(ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-*.a 2>/dev/null)" ] || \
	  { echo "fuzz: $(FZ_CC) or libFuzzer missing (make deps installs clang and libclang-rt-14-dev)"; exit 1; }

fuzz-build: fuzz-deps $(FZ_BINS)

# Seeds from the real files (fuzz/seeds.sh); needs the normal build's tools.
fuzz-seeds: $(B)/ripwatch $(B)/ripwatch-synth $(B)/ripwatch-lut
	@bash fuzz/seeds.sh $(B) $(FB) $(RW_DATA)

$(addprefix fuzz-run-,$(FUZZ_TARGETS)): fuzz-run-%: $(FB)/fuzz_%
	@bash fuzz/run.sh fuzz $(FB) $* $(FUZZ_RUN_SECONDS) $(FUZZ_RSS_MB)

$(addprefix fuzz-regress-,$(FUZZ_TARGETS)): fuzz-regress-%: $(FB)/fuzz_%
	@bash fuzz/run.sh regress $(FB) $*

# (the harnesses are built FUZZ_JOBS at a time whatever the outer -j)
fuzz: fuzz-deps
	@$(MAKE) --no-print-directory -j$(FUZZ_JOBS) fuzz-build
	@$(MAKE) --no-print-directory fuzz-seeds
	@$(MAKE) --no-print-directory FUZZ_RUN_SECONDS=$(FUZZ_SECONDS) $(addprefix fuzz-run-,$(FUZZ_TARGETS))

fuzz-ci: fuzz-deps
	@$(MAKE) --no-print-directory -j$(FUZZ_JOBS) fuzz-build
	@$(MAKE) --no-print-directory fuzz-seeds
	@$(MAKE) --no-print-directory -j$(FUZZ_JOBS) FUZZ_RUN_SECONDS=$(FUZZ_CI_SECONDS) \
	  $(addprefix fuzz-run-,$(FUZZ_TARGETS))
	@echo "make fuzz-ci: $(words $(FUZZ_TARGETS)) harnesses, $(FUZZ_CI_SECONDS) s each, no report"

fuzz-regress: fuzz-deps
	@$(MAKE) --no-print-directory -j$(FUZZ_JOBS) fuzz-build
	@$(MAKE) --no-print-directory fuzz-seeds
	@$(MAKE) --no-print-directory $(addprefix fuzz-regress-,$(FUZZ_TARGETS))
	@echo "make fuzz-regress: every seed and regression input ran clean"
# (the dependency files under build/fuzz are included by the Makefile's own
# -include of build/**/*.d)
