# ripwatch - build, test, demo, bench.
#
#   make deps    install the Debian packages the build and tests need (no-op when present)
#   make         build the program and the tools into build/
#   make test    unit tests (plain and under ASan+UBSan) and end-to-end tests
#   make demo    make a synthetic clip, replay it, write demo/out/{likelihood.pgm,heatmap.png,rips.json}
#   make bench   per-stage timings and Horn-Schunck vs OpenCV Farneback, side by side;
#                writes bench.json and the README's speed table from it
#   make evaluate  the paper's method comparison on synthetic clips (docs/evaluation.md),
#                  detection on the independent renderer's scenes (docs/detection.md)
#   make valgrind  every unit test and the program's paths under memcheck (docs/reliability.md)
#   make soak    24 h of frames through ripwatch run with a Modbus client (SOAK_HOURS=24)
#   make fuzz    every libFuzzer harness for FUZZ_SECONDS (docs/fuzzing.md); make fuzz-ci and
#                make fuzz-regress are the short pass and the regression inputs of make test
#   make format-check  every C/C++ source in the style of .clang-format (part of make test);
#                make format rewrites them so
#   make install install the program, tools, systemd unit, example config and docs
#                (PREFIX=/usr/local, DESTDIR for staging; docs/deploy.md)
#   make CROSS=aarch64-linux-gnu-   the C-only part (core, Y4M and V4L2 sources, the
#                unit tests that need no OpenCV/GeographicLib/libmodbus) for 64-bit ARM
#                into build-aarch64/; make cross-test runs those tests under qemu-aarch64
#   LIBCAMERA=0  build without libcamera (libcamera:N then says so at run time)
#
# Layout: src/ + include/ portable C11 core (libc only); platform/ adapters
# (files, OpenCV shim in C++); tools/ host programs; tests/ cmocka + shell.

CC      ?= cc
CXX     ?= c++
ifeq ($(origin CC),default)
CC := gcc
endif
ifeq ($(origin CXX),default)
CXX := g++
endif

B       := build
OPT     ?= -O2
WARN    := -Wall -Wextra -Werror
# The core (src/) sees include/ only, so a platform header in it fails to
# compile; everything else sees platform/ too (PLAT_INC, emptied for src/).
PLAT_INC := -Iplatform
CFLAGS_ = -std=c11 $(OPT) -g $(WARN) -Iinclude $(PLAT_INC) -D_POSIX_C_SOURCE=200809L
CXXFLAGS_ := -std=c++17 $(OPT) -g $(WARN) -Iinclude -Iplatform -I/usr/include/opencv4
# libavutil: the OpenCV shim routes FFmpeg's log (the same libavutil that
# OpenCV's videoio links) through ripwatch's own (platform/rw_cv.cpp).
CV_LIBS := -lopencv_videoio -lopencv_imgcodecs -lopencv_imgproc -lopencv_core \
	-lavutil
# The tools' and tests' part of the shim (platform/rw_cv_tools.cpp: optical
# flow, video writer) needs OpenCV's video module too; the program does not.
CV_TOOL_LIBS = -lopencv_video $(CV_LIBS)
GEO_LIBS := -lGeographicLib
MB_LIBS := -lmodbus -lpthread
# SQLite (platform/rw_gpkg.c, the base station's GeoPackage history): linked into
# ripwatch-base and the tests only; the program does not use it.
SQL_LIBS := -lsqlite3
# libmosquitto (platform/rw_mqtt.c, the base station's MQTT publisher): linked where it is
# used (ripwatch-base, tests/support/mqtt_pub, the hub's unit test) and into the sanitised
# tests, which link every platform object.
MQTT_LIBS := -lmosquitto
# The base station's map page server (tools/base/http.c): libmicrohttpd.
HTTP_LIBS := -lmicrohttpd
# libcamera (platform/rw_libcamera.cpp): used when pkg-config finds it, unless LIBCAMERA=0.
LIBCAMERA ?= $(shell pkg-config --exists libcamera 2>/dev/null && echo 1 || echo 0)
ifeq ($(LIBCAMERA),1)
LC_CFLAGS := $(shell pkg-config --cflags libcamera) -DRW_HAVE_LIBCAMERA=1
LC_LIBS   := $(shell pkg-config --libs libcamera)
endif
CV_LIBS += $(LC_LIBS)
CMOCKA  := -lcmocka
SAN     := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

# Debian packages: build (OpenCV in the modules used only, libavutil for FFmpeg's log), tests
# (cmocka), fuzzing (clang, libFuzzer).
DEB_PKGS := gcc g++ make pkg-config libcmocka-dev \
	libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev \
	libopencv-videoio-dev libopencv-video-dev libavutil-dev python3 python3-venv \
	libgeographiclib-dev geographiclib-tools libmodbus-dev socat \
	libcamera-dev libsqlite3-dev gdal-bin libmicrohttpd-dev libjs-leaflet \
	chromium chromium-driver python3-selenium gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user clang libclang-rt-14-dev clang-format
# Cross tests (make cross-test): cmocka for arm64 through Debian multiarch.
CROSS_DEB_PKGS := libcmocka-dev:arm64
# The MQTT publisher (libmosquitto), its test's broker and reader (tests/e2e/mqtt.sh).
DEB_PKGS += libmosquitto-dev mosquitto mosquitto-clients

# MAVLink (platform/rw_mavlink.c): the C headers of the `common` dialect,
# MAVLink 2, generated at build time by pymavlink's mavgen as PX4 and
# ArduPilot do; pymavlink comes from PyPI into a virtual environment under
# build/ (never the system's), and the e2e tests use it as the autopilot.
# Nothing generated is committed (docs/mavlink.md).
PYMAVLINK := pymavlink==2.4.50 pyserial==3.5
VENV      := $(B)/venv
VENV_OK   := $(VENV)/.pymavlink-2.4.50-pyserial-3.5
MAVGEN    := $(B)/mavlink
MAVLINK_H := $(MAVGEN)/common/mavlink.h

CORE_SRC := $(wildcard src/*.c)
PLAT_C   := $(filter-out platform/ripwatch_main.c,$(wildcard platform/*.c))
TOOL_CXX := platform/rw_cv_tools.cpp
PLAT_CXX := $(filter-out $(TOOL_CXX),$(wildcard platform/*.cpp))
TOOLS    := $(patsubst tools/%.c,$(B)/%,$(wildcard tools/*.c))
# ripwatch-surf (tools/surf/): the tests' independent clip renderer; C11 and
# libm only, none of the project's headers or libraries (docs/surf.md).
SURF_SRC := $(wildcard tools/surf/*.c)
SURF_OBJ := $(patsubst %.c,$(B)/obj/%.o,$(SURF_SRC))
SURF_OPT ?= -O3
# ripwatch-synth (tools/synth/): the synthetic clip maker; its scene and camera
# are its own, its I/O goes through platform/ (files, PGM, Y4M, OpenCV's AVI).
SYNTH_SRC := $(wildcard tools/synth/*.c)
SYNTH_OBJ := $(patsubst %.c,$(B)/obj/%.o,$(SYNTH_SRC))
# ripwatch-base (tools/base/): the base station; its page's files are tools/base/web.
BASE_SRC := $(wildcard tools/base/*.c)
BASE_OBJ := $(patsubst %.c,$(B)/obj/%.o,$(BASE_SRC))
WEB_FILES := $(wildcard tools/base/web/*)
UNIT_SRC := $(wildcard tests/test_*.c)
TEST_HELPERS := $(filter-out $(UNIT_SRC),$(wildcard tests/*.c))
# Standalone helper programs for the e2e tests (not linked into unit tests).
SUPPORT := $(patsubst tests/support/%.c,$(B)/support/%,$(filter-out tests/support/malloc_count.c tests/support/fault_inject.c,$(wildcard tests/support/*.c)))

CORE_OBJ := $(patsubst %.c,$(B)/obj/%.o,$(CORE_SRC))
PLAT_OBJ := $(patsubst %.c,$(B)/obj/%.o,$(PLAT_C)) $(patsubst %.cpp,$(B)/obj/%.o,$(PLAT_CXX))
HELP_OBJ := $(patsubst %.c,$(B)/obj/%.o,$(TEST_HELPERS))
UNITS    := $(patsubst tests/%.c,$(B)/tests/%,$(UNIT_SRC))

SCORE_OBJ := $(patsubst %.c,$(B)/san/%.o,$(CORE_SRC))
SPLAT_OBJ := $(patsubst %.c,$(B)/san/%.o,$(PLAT_C)) $(patsubst %.cpp,$(B)/san/%.o,$(PLAT_CXX))
SHELP_OBJ := $(patsubst %.c,$(B)/san/%.o,$(TEST_HELPERS))
SUNITS    := $(patsubst tests/%.c,$(B)/san-tests/%,$(UNIT_SRC))

PROGS := $(B)/ripwatch $(TOOLS) $(B)/ripwatch-base $(B)/ripwatch-synth $(B)/ripwatch-surf

.PHONY: all deps deps-cross test unit unit-san unit-lanes check-lanes cross-test-if-tools e2e demo bench evaluate clean docs-check format format-check install cross cross-test
.DEFAULT_GOAL := all
# Keep the tools' and tests' objects (make would delete them as intermediates
# and rebuild every tool on the next run).
.SECONDARY:

all: $(PROGS)

deps:
	@missing=""; for p in $(DEB_PKGS); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q '^install ok installed$$' || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "make deps: installing$$missing"; \
	  if [ "$$(id -u)" != 0 ]; then SUDO=sudo; else SUDO=; fi; \
	  $$SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q --no-install-recommends $$missing; \
	fi
	@$(MAKE) --no-print-directory deps-cross || echo "make deps: arm64 cmocka not installed: make cross-test will be skipped"
	@$(MAKE) --no-print-directory $(VENV_OK)

# pymavlink (PyPI) in build/venv, and the headers mavgen generates from its
# copy of the message definitions.
$(VENV_OK):
	@echo "make: pymavlink into $(VENV) (PyPI)"
	rm -rf $(VENV) && python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q --disable-pip-version-check $(PYMAVLINK)
	touch $@

$(MAVLINK_H): $(VENV_OK)
	rm -rf $(MAVGEN)
	$(VENV)/bin/python -m pymavlink.tools.mavgen --lang=C --wire-protocol=2.0 --output=$(MAVGEN) \
	  "$$($(VENV)/bin/python -c 'import os, pymavlink; print(os.path.dirname(pymavlink.__file__))')/dialects/v20/common.xml"
	@test -f $@

# Only the MAVLink files see the generated headers (as system headers: their
# own warnings are not ours).
MAV_USERS := platform/rw_mavlink tests/test_mavlink
$(foreach u,$(MAV_USERS),$(B)/obj/$(u).o $(B)/san/$(u).o): CFLAGS_ += -isystem $(MAVGEN)
$(foreach u,$(MAV_USERS),$(B)/obj/$(u).o $(B)/san/$(u).o): $(MAVLINK_H)

# arm64 cmocka for the cross tests (multiarch; about 15 s on a fresh machine).
deps-cross:
	@if [ "$$(id -u)" != 0 ]; then SUDO=sudo; else SUDO=; fi; \
	if ! dpkg-query -W -f='$${Status}\n' $(CROSS_DEB_PKGS) 2>/dev/null | grep -q '^install ok installed$$'; then \
	  echo "make deps-cross: installing $(CROSS_DEB_PKGS) (dpkg --add-architecture arm64)"; \
	  $$SUDO dpkg --add-architecture arm64 && $$SUDO apt-get update -q && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q --no-install-recommends $(CROSS_DEB_PKGS); \
	fi

$(B)/obj/src/%.o $(B)/san/src/%.o: PLAT_INC :=

$(B)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_) -MMD -MP -c $< -o $@

# The per-pixel kernels (optical flow, conversion, masks, texture, camera
# motion, water cue, fusion, shoreline, the pipeline's own steps) are built at -O3: their plain-C loops are only
# vectorised there. FLOW_OPT= keeps the global OPT for them.
FLOW_OPT ?= -O3
PIXEL_SRC := $(wildcard src/rw_hs*.c) src/rw_fixed.c src/rw_fixed_avx2.c src/rw_fixed_neon.c src/rw_plane.c \
  $(wildcard src/rw_flow*.c) src/rw_convert.c src/rw_convert_neon.c src/rw_mask.c \
  src/rw_texture.c src/rw_motion.c src/rw_activity.c src/rw_fusion.c src/rw_current.c src/rw_timex.c src/rw_glare.c src/rw_picture.c src/rw_pipeline.c src/rw_shore.c
$(patsubst %.c,$(B)/obj/%.o,$(PIXEL_SRC)): CFLAGS_ += $(FLOW_OPT)

$(B)/obj/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS_) -MMD -MP -c $< -o $@

$(B)/obj/platform/rw_libcamera.o $(B)/san/platform/rw_libcamera.o: CXXFLAGS_ += $(LC_CFLAGS)

$(B)/san/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_) $(SAN) -O1 -MMD -MP -c $< -o $@

$(B)/san/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS_) $(SAN) -O1 -MMD -MP -c $< -o $@

$(B)/libripwatch_core.a: $(CORE_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

$(B)/libripwatch_platform.a: $(PLAT_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

LIBS := $(B)/libripwatch_platform.a $(B)/libripwatch_core.a

$(B)/ripwatch: $(B)/obj/platform/ripwatch_main.o $(LIBS)
	$(CXX) -o $@ $^ $(CV_LIBS) $(GEO_LIBS) $(MB_LIBS) -lm

# The tools' and tests' library: the OpenCV shim's part only they use.
$(B)/libripwatch_tools.a: $(patsubst %.cpp,$(B)/obj/%.o,$(TOOL_CXX))
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

TOOL_LIBS := $(B)/libripwatch_tools.a $(LIBS)

$(B)/%: $(B)/obj/tools/%.o $(TOOL_LIBS)
	$(CXX) -o $@ $^ $(CV_TOOL_LIBS) $(GEO_LIBS) $(MB_LIBS) -lm

$(B)/ripwatch-base: $(BASE_OBJ) $(TOOL_LIBS)
	$(CXX) -o $@ $^ $(CV_TOOL_LIBS) $(GEO_LIBS) $(MB_LIBS) $(SQL_LIBS) $(HTTP_LIBS) $(MQTT_LIBS) -lm

$(B)/ripwatch-synth: $(SYNTH_OBJ) $(TOOL_LIBS)
	$(CXX) -o $@ $^ $(CV_TOOL_LIBS) $(GEO_LIBS) $(MB_LIBS) -lm

$(B)/obj/tools/surf/%.o: tools/surf/%.c
	@mkdir -p $(dir $@)
	$(CC) -std=c11 $(SURF_OPT) -g $(WARN) -D_POSIX_C_SOURCE=200809L -fno-math-errno -fno-trapping-math -MMD -MP -c $< -o $@

$(B)/ripwatch-surf: $(SURF_OBJ)
	$(CC) -o $@ $^ -lm

$(B)/tests/%: $(B)/obj/tests/%.o $(HELP_OBJ) $(TOOL_LIBS)
	@mkdir -p $(dir $@)
	$(CXX) -o $@ $^ $(TOOL_LIBS) $(CMOCKA) $(CV_TOOL_LIBS) $(GEO_LIBS) $(MB_LIBS) $(SQL_LIBS) $(MQTT_LIBS) -lm

# the base station's hub, unit-tested (tests/test_basehub.c)
$(B)/obj/tests/test_basehub.o $(B)/san/tests/test_basehub.o: CFLAGS_ += -Itools/base
$(B)/tests/test_basehub: $(B)/obj/tools/base/hub.o
$(B)/san-tests/test_basehub: $(B)/san/tools/base/hub.o

$(B)/san-tests/%: $(B)/san/tests/%.o $(SHELP_OBJ) $(SPLAT_OBJ) $(patsubst %.cpp,$(B)/san/%.o,$(TOOL_CXX)) $(SCORE_OBJ)
	@mkdir -p $(dir $@)
	$(CXX) $(SAN) -o $@ $^ $(CMOCKA) $(CV_TOOL_LIBS) $(GEO_LIBS) $(MB_LIBS) $(SQL_LIBS) $(MQTT_LIBS) -lm

$(B)/support/%: $(B)/obj/tests/support/%.o $(LIBS)
	@mkdir -p $(dir $@)
	$(CXX) -o $@ $^ $(CV_LIBS) $(GEO_LIBS) $(MB_LIBS) $(SQL_LIBS) $(MQTT_LIBS) -lm

$(B)/malloc_count.so: tests/support/malloc_count.c
	@mkdir -p $(dir $@)
	$(CC) -std=c11 -O2 -Wall -Wextra -Werror -fPIC -shared -o $@ $<

unit: $(UNITS)
	@set -e; for t in $(UNITS); do echo "== $$t"; $$t; done

unit-san: $(SUNITS)
	@set -e; for t in $(SUNITS); do echo "== $$t (ASan+UBSan)"; \
	  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 $$t; done

# make test's unit tests: the plain and the sanitised builds side by side (2
# cores), each lane's log printed when both are done; either failing fails.
unit-lanes: $(UNITS) $(SUNITS)
	$(call two_lanes,unit,$(MAKE) --no-print-directory unit,unit-san,$(MAKE) --no-print-directory unit-san)

# $(call two_lanes,A,CMD_A,B,CMD_B): the two commands side by side (2 cores),
# each into $(B)/A.log and $(B)/B.log, both logs printed when both are done;
# either failing fails.
define two_lanes
@{ $(2); } > $(B)/$(1).log 2>&1 & a=$$!; \
	{ $(4); } > $(B)/$(3).log 2>&1 & b=$$!; \
	wait $$a; ra=$$?; wait $$b; rb=$$?; \
	cat $(B)/$(1).log $(B)/$(3).log; \
	echo "$(1): $$([ $$ra -eq 0 ] && echo passed || echo FAILED), $(3): $$([ $$rb -eq 0 ] && echo passed || echo FAILED)"; \
	[ $$ra -eq 0 ] && [ $$rb -eq 0 ]
endef

# Two lanes side by side (2 cores): the scripts that time a link, a stream or
# a process in one, the rest (renders, replays) in the other; each lane's log
# is printed when both are done, and any failure fails the target.
E2E_TIMED = tests/e2e/modbus.sh tests/e2e/base_history.sh tests/e2e/live.sh tests/e2e/faults.sh tests/e2e/soak_short.sh tests/e2e/mavlink.sh \
            tests/e2e/security.sh tests/e2e/no_alloc.sh tests/e2e/mqtt.sh tests/e2e/base_storm.sh
E2E_OTHER = $(filter-out $(E2E_TIMED) tests/e2e/lib.sh,$(sort $(wildcard tests/e2e/*.sh)))
e2e: $(PROGS) $(B)/malloc_count.so $(SUPPORT)
	@mkdir -p $(B)/e2e
	@lane() { log=$$1; shift; rc=0; for t in "$$@"; do echo "== $$t"; s=$$(date +%s); \
	    bash $$t $(B) || rc=1; echo "== $$t: $$(( $$(date +%s) - s )) s"; done > $$log 2>&1; return $$rc; }; \
	lane $(B)/e2e/timed.log $(E2E_TIMED) & a=$$!; \
	lane $(B)/e2e/other.log $(E2E_OTHER) & b=$$!; \
	wait $$a; ra=$$?; wait $$b; rb=$$?; \
	cat $(B)/e2e/timed.log $(B)/e2e/other.log; \
	echo "e2e: timed lane $$([ $$ra -eq 0 ] && echo passed || echo FAILED), other lane $$([ $$rb -eq 0 ] && echo passed || echo FAILED)"; \
	[ $$ra -eq 0 ] && [ $$rb -eq 0 ]

# The README's test command. deps first so a fresh machine works.
test: deps
	$(MAKE) -j2 all
	$(MAKE) -j2 unit-lanes
	$(MAKE) e2e
	$(MAKE) fuzz-regress
	$(MAKE) fuzz-ci
	$(MAKE) docs-check
	$(MAKE) format-check
	$(MAKE) check-lanes
	@echo "make test: all suites passed"

# make test's single-core checks side by side (2 cores): memcheck in one lane,
# the aarch64 build and its tests under qemu in the other; each lane's log is
# printed when both are done, and either failing fails.
check-lanes: $(PROGS) $(UNITS)
	$(call two_lanes,valgrind-fast,$(MAKE) --no-print-directory valgrind-fast,cross-test,$(MAKE) --no-print-directory cross-test-if-tools)

cross-test-if-tools:
	@if command -v aarch64-linux-gnu-gcc >/dev/null && command -v qemu-aarch64 >/dev/null && \
	    [ -e /usr/lib/aarch64-linux-gnu/libcmocka.so ]; then $(MAKE) --no-print-directory cross-test; \
	  else echo "cross-test skipped: aarch64-linux-gnu-gcc, qemu-aarch64 or arm64 cmocka missing (make deps)"; fi

docs-check: $(B)/ripwatch
	@$(B)/ripwatch config --markdown > $(B)/config.md.new
	@cmp -s $(B)/config.md.new docs/config.md || { echo "docs/config.md is out of date: run '$(B)/ripwatch config --markdown > docs/config.md'"; diff -u docs/config.md $(B)/config.md.new | head -40; exit 1; }
	@echo "docs/config.md matches the configuration table"
	@python3 tools/bench_table.py --check README.md
	@missing=""; for f in $$(cd src && ls *.c) $$(cd platform && ls *.c *.cpp) $$(cd tools && ls -p | grep -v /) \
	    $$(cd tools && ls -d */); do grep -qF "\`$$f\`" docs/architecture.md || missing="$$missing $$f"; done; \
	  if [ -n "$$missing" ]; then echo "docs/architecture.md does not name:$$missing"; exit 1; fi; \
	  echo "docs/architecture.md names every file of src/, platform/ and tools/"

# Every C and C++ source in .clang-format's style (Debian 12's clang-format 14;
# another version may lay out a few lines differently). make format rewrites them.
FORMAT_SRC := $(wildcard src/*.c src/*.h include/*.h platform/*.c platform/*.h platform/*.cpp \
  platform/*.hpp tools/*.c tools/*.h tools/*/*.c tools/*/*.h tests/*.c tests/*.h tests/support/*.c fuzz/*.c fuzz/*.h)
format-check:
	@clang-format --dry-run --Werror $(FORMAT_SRC) && \
	  echo "format-check: $(words $(FORMAT_SRC)) files in the style of .clang-format"
format:
	clang-format -i $(FORMAT_SRC)

# The README's main job: a clip the project makes, replayed into heatmap + alerts.
demo: deps
	$(MAKE) all
	$(B)/ripwatch-synth --scene one-rip --seed 1 --frames 450 --out demo/clip
	$(B)/ripwatch replay demo/clip/video.y4m --config demo/clip/pose.ini --out demo/out
	$(B)/ripwatch-eval --likelihood demo/out/likelihood.pgm --truth demo/clip/truth_rip.pgm --water demo/clip/truth_water.pgm

# Timings side by side, then (with valgrind) the instructions per pixel-iteration
# of the Horn-Schunck kernel on an x86-64-v3 build: callgrind counts only inside
# rw_hs_iterate, runs of 2 and 32 iterations (one pass of the wavefront each, so
# the coefficient rows cancel), the difference per 30 w h.
bench: deps
	$(MAKE) all
	$(B)/ripwatch-bench
	@if command -v valgrind >/dev/null 2>&1; then \
	  $(MAKE) --no-print-directory B=$(B)/v3 OPT="-O2 -march=x86-64-v3" $(B)/v3/ripwatch-bench >/dev/null && \
	  for n in 2 32; do valgrind --tool=callgrind --toggle-collect=rw_hs_iterate \
	    --callgrind-out-file=$(B)/v3/callgrind.$$n.out $(B)/v3/ripwatch-bench --kernel $$n >/dev/null 2>&1 || exit 1; done && \
	  $(B)/ripwatch-bench --callgrind $(B)/v3/callgrind.2.out $(B)/v3/callgrind.32.out; \
	else echo "valgrind not installed: no instruction counts (apt-get install valgrind)"; fi
	python3 tools/bench_table.py --write README.md bench.json

# The paper's comparison on the synthetic clips: docs/evaluation.md and the PR
# curves in docs/img/pr-curves.png (a few minutes); detection on the
# independent renderer's scenes, a held-out seed and three 5-minute watches:
# docs/detection.md and its pictures (about 100 minutes); the real frames'
# pictures in docs/img/real.
evaluate: deps
	$(MAKE) all
	python3 tools/evaluate.py --build $(B) --out docs
	python3 tools/evaluate_rips.py --build $(B) --out docs
	sh tools/real_pictures.sh $(B) docs/img/real

clean:
	rm -rf $(B) build-aarch64 demo

# ---- install (docs/deploy.md) ----
PREFIX     ?= /usr/local
BINDIR     ?= $(PREFIX)/bin
SYSCONFDIR ?= $(if $(filter /usr,$(PREFIX)),/etc,$(PREFIX)/etc)
UNITDIR    ?= $(PREFIX)/lib/systemd/system
DOCDIR     ?= $(PREFIX)/share/doc/ripwatch
# the map page's files, where ripwatch-base looks for them beside itself (BINDIR/../share/ripwatch/web)
WEBDIR     ?= $(PREFIX)/share/ripwatch/web
install: $(PROGS)
	install -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(UNITDIR) $(DESTDIR)$(DOCDIR) $(DESTDIR)$(SYSCONFDIR)
	install -m 0755 $(PROGS) $(DESTDIR)$(BINDIR)/
	sed -e 's|@BINDIR@|$(BINDIR)|g' -e 's|@DOCDIR@|$(DOCDIR)|g' -e 's|@SYSCONFDIR@|$(SYSCONFDIR)|g' deploy/ripwatch.service \
	  > $(DESTDIR)$(UNITDIR)/ripwatch.service && chmod 0644 $(DESTDIR)$(UNITDIR)/ripwatch.service
	install -m 0644 deploy/ripwatch.conf $(DESTDIR)$(DOCDIR)/ripwatch.conf.example
	@if [ -e $(DESTDIR)$(SYSCONFDIR)/ripwatch.conf ]; then \
	  echo "install: keeping the existing $(DESTDIR)$(SYSCONFDIR)/ripwatch.conf (example in $(DOCDIR))"; \
	else install -m 0644 deploy/ripwatch.conf $(DESTDIR)$(SYSCONFDIR)/ripwatch.conf; fi
	install -m 0644 README.md docs/*.md $(DESTDIR)$(DOCDIR)/
	install -d $(DESTDIR)$(DOCDIR)/img
	install -m 0644 docs/img/*.png $(DESTDIR)$(DOCDIR)/img/
	install -d $(DESTDIR)$(WEBDIR)
	install -m 0644 $(WEB_FILES) $(DESTDIR)$(WEBDIR)/

# ---- 64-bit ARM: C-only build and tests under qemu (docs/deploy.md) ----
# The unit tests that need only the core and the C platform files; the
# OpenCV, GeographicLib and libmodbus parts need those libraries for arm64.
CROSS_DEFAULT := aarch64-linux-gnu-
XB       := build-aarch64
XPLAT_C  := platform/rw_y4m.c platform/rw_source.c platform/rw_v4l2.c platform/rw_file.c \
	platform/rw_pnm.c platform/rw_cfgfile.c platform/rw_log.c platform/rw_sdnotify.c platform/rw_srt.c
# (a test that includes one of those headers at the start of a line is left
# out; tests/test_v4l2.c indents its host-only include on purpose)
XTESTS   := $(filter-out $(foreach t,$(UNIT_SRC),$(if $(shell grep -lE '^#include "rw_(cv|geo|lutbuild|modbus|georip|output|live|libcamera|mavlink|tlog|gpkg|pool)\.h"' $(t)),$(t))),$(UNIT_SRC))
XCFLAGS  = -std=c11 -O2 -g $(WARN) -Iinclude $(PLAT_INC) -D_POSIX_C_SOURCE=200809L -DRW_HAVE_CXX=0
XOBJ     := $(patsubst %.c,$(XB)/obj/%.o,$(CORE_SRC) $(XPLAT_C) $(TEST_HELPERS))
XUNITS   := $(patsubst tests/%.c,$(XB)/tests/%,$(XTESTS))
ifneq ($(CROSS),)
.DEFAULT_GOAL := cross
endif
.PRECIOUS: $(XB)/obj/%.o
$(XB)/obj/src/%.o: PLAT_INC :=
cross: $(XUNITS) $(XB)/libripwatch_c.a
$(XB)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(or $(CROSS),$(CROSS_DEFAULT))gcc $(XCFLAGS) -MMD -MP -c $< -o $@
$(XB)/libripwatch_c.a: $(filter-out $(XB)/obj/tests/%,$(XOBJ))
	rm -f $@ && $(or $(CROSS),$(CROSS_DEFAULT))ar rcs $@ $^
$(XB)/tests/%: $(XB)/obj/tests/%.o $(XB)/libripwatch_c.a $(patsubst %.c,$(XB)/obj/%.o,$(TEST_HELPERS))
	@mkdir -p $(dir $@)
	$(or $(CROSS),$(CROSS_DEFAULT))gcc -o $@ $< $(patsubst %.c,$(XB)/obj/%.o,$(TEST_HELPERS)) $(XB)/libripwatch_c.a -lcmocka -lm
cross-test: $(XUNITS)
	@set -e; [ "$$(od -An -tx1 -j18 -N2 $(firstword $(XUNITS)) | tr -d ' ')" = b700 ] || \
	  { echo "cross-test: $(firstword $(XUNITS)) is not an aarch64 ELF"; exit 1; }; \
	for t in $(XUNITS); do echo "== $$t (aarch64, qemu)"; \
	  RW_TEST_QUICK=1 qemu-aarch64 -L /usr/aarch64-linux-gnu $$t; done

# ---- faults, valgrind, soak (docs/reliability.md) ----
# fault_inject.so: LD_PRELOAD fault injector for tests/e2e/faults.sh.
# valgrind-fast (in make test): the replay path and the quick unit tests under
# memcheck; valgrind: every unit test too. soak: SOAK_HOURS of frames at 30 fps.
DEB_PKGS += valgrind strace
VG := valgrind -q --leak-check=full --errors-for-leak-kinds=definite,indirect \
	--error-exitcode=99 --suppressions=tests/valgrind.supp
VG_SLOW := test_flow test_hs test_lutbuild test_pipeline test_geo test_srt test_sources test_v4l2 \
           test_current test_subpixel
SOAK_HOURS ?= 24
.PHONY: valgrind valgrind-fast soak
e2e: $(B)/fault_inject.so
$(B)/fault_inject.so: tests/support/fault_inject.c
	@mkdir -p $(dir $@)
	$(CC) -std=c11 -O2 -Wall -Wextra -Werror -fPIC -shared -o $@ $< -ldl
valgrind-fast: $(PROGS) $(UNITS)
	@VG="$(VG)" bash tests/valgrind.sh $(B) fast $(VG_SLOW)
valgrind: $(PROGS) $(UNITS)
	@VG="$(VG)" bash tests/valgrind.sh $(B) all
soak: $(PROGS) $(SUPPORT)
	bash tests/soak/soak.sh $(B) $(SOAK_HOURS)

-include $(shell find $(B) -name '*.d' 2>/dev/null)
-include $(shell find $(XB) -name '*.d' 2>/dev/null)
include fuzz/fuzz.mk
