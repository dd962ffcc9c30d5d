# avface build. `make` builds every program into bin/; `make test` runs the suite;
# `make check-asan` runs the same suite under AddressSanitizer + UBSan; `make fuzz` fuzzes the
# parsers; `make bench` prints the benchmark JSON lines. Layout: cmd/NAME.c (or cmd/NAME/*.c)
# is program bin/NAME; lib/DOMAIN/*.c[pp] is the shared library; schemas/*.frame generate the
# frame codec tables; tests/unit/test_*.c are C unit tests, tests/cmd/*.sh program tests.

BUILD ?= build
BIN   ?= bin
CC    ?= gcc
CXX   ?= g++
OPT   ?= -O2
SAN   ?=
V     ?= 0
# Quiet build lines ("CC file") unless V=1.
ifeq ($(V),1)
Q :=
say = @true
else
Q := @
say = @echo "  $(1) $(2)"
endif

CPPFLAGS += -Ilib -Icmd -I$(BUILD)/gen -D_GNU_SOURCE $(shell pkg-config --cflags opencv4 OpenEXR libfreenect 2>/dev/null)
CFLAGS   += -std=c11 $(OPT) -g -Wall -Wextra -Werror -fno-strict-aliasing $(SAN)
CXXFLAGS += -std=c++17 $(OPT) -g -Wall -Wextra -Werror $(SAN)
LDFLAGS  += $(SAN) -Wl,--as-needed

# Every dependency is listed once here; --as-needed keeps each program linked only to what it
# uses, so a program gains a library just by calling it.
PKGS   := sndfile soxr zlib opencv4 OpenEXR libusb-1.0 libfreenect alsa openblas lapacke \
          espeak-ng liblo libpng libjpeg libtiff-4
PKGS   += libavformat libavcodec libswscale libswresample libavutil
LDLIBS += $(shell pkg-config --libs $(PKGS) 2>/dev/null) \
          -lflite_cmu_us_kal16 -lflite_cmu_us_kal -lflite_cmu_us_awb -lflite_cmu_us_rms \
          -lflite_cmu_us_slt -lflite_usenglish -lflite_cmulex -lflite \
          -lflann -llz4 -lcholmod -lXNNPACK -lpthread -lm

SCHEMAS   := $(sort $(wildcard schemas/*.frame))
GEN_H     := $(BUILD)/gen/frame_schema.h
GEN_C     := $(BUILD)/gen/frame_schema.c
LIB_C     := $(sort $(wildcard lib/*/*.c))
LIB_CXX   := $(sort $(wildcard lib/*/*.cpp))
LIB_OBJ   := $(LIB_C:%.c=$(BUILD)/obj/%.o) $(LIB_CXX:%.cpp=$(BUILD)/obj/%.o) $(BUILD)/obj/gen/frame_schema.o
LIBA      := $(BUILD)/libavface.a

CMD_COMMON := $(sort $(wildcard cmd/common/*.c))
CMD_COMMON_OBJ := $(CMD_COMMON:%.c=$(BUILD)/obj/%.o)
PROGS_FILE := $(notdir $(basename $(wildcard cmd/*.c)))
PROGS_DIR  := $(filter-out common,$(notdir $(patsubst %/,%,$(dir $(wildcard cmd/*/*.c)))))
PROGS      := $(sort $(PROGS_FILE) $(PROGS_DIR))
PROG_BINS  := $(PROGS:%=$(BIN)/%)

UNIT_SRC  := $(sort $(wildcard tests/unit/test_*.c))
UNIT_BINS := $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/%)

all: $(PROG_BINS)

$(BUILD)/tools/schemagen: tools/schemagen.c
	@mkdir -p $(dir $@)
	$(call say,CC,$@)
	$(Q)$(CC) -std=c11 -O1 -Wall -Wextra -Werror -o $@ $<

$(GEN_H) $(GEN_C) &: $(BUILD)/tools/schemagen $(SCHEMAS)
	@mkdir -p $(BUILD)/gen
	$(call say,GEN,$(GEN_H))
	$(Q)$(BUILD)/tools/schemagen $(GEN_H) $(GEN_C) $(SCHEMAS)

$(BUILD)/obj/gen/frame_schema.o: $(GEN_C) $(GEN_H)
	@mkdir -p $(dir $@)
	$(call say,CC,$<)
	$(Q)$(CC) $(CPPFLAGS) $(CFLAGS) -MMD -MP -c -o $@ $<

$(BUILD)/obj/%.o: %.c $(GEN_H)
	@mkdir -p $(dir $@)
	$(call say,CC,$<)
	$(Q)$(CC) $(CPPFLAGS) $(CFLAGS) -MMD -MP -c -o $@ $<

$(BUILD)/obj/%.o: %.cpp $(GEN_H)
	@mkdir -p $(dir $@)
	$(call say,CXX,$<)
	$(Q)$(CXX) $(CPPFLAGS) $(CXXFLAGS) -MMD -MP -c -o $@ $<

$(LIBA): $(LIB_OBJ)
	@rm -f $@
	$(call say,AR,$@)
	$(Q)ar rcs $@ $^

# The objects of program $(1): cmd/$(1).c or every cmd/$(1)/*.c.
cmd_objs = $(patsubst %.c,$(BUILD)/obj/%.o,$(wildcard cmd/$(1).c cmd/$(1)/*.c))

.SECONDEXPANSION:
$(BIN)/%: $$(call cmd_objs,$$*) $(CMD_COMMON_OBJ) $(LIBA)
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(CXX) $(LDFLAGS) -o $@ $^ $(LDLIBS)

$(BUILD)/tests/%: $(BUILD)/obj/tests/unit/%.o $(LIBA)
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(CXX) $(LDFLAGS) -o $@ $^ $(LDLIBS)

# The unit tests of cmd/common (test_opts, test_cli*) link its objects too.
CMD_UNIT_BINS := $(filter $(BUILD)/tests/test_opts $(BUILD)/tests/test_cli%,$(UNIT_BINS))
$(CMD_UNIT_BINS): $(BUILD)/tests/%: $(BUILD)/obj/tests/unit/%.o $(CMD_COMMON_OBJ) $(LIBA)
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(CXX) $(LDFLAGS) -o $@ $^ $(LDLIBS)

test: all $(UNIT_BINS)
	@BIN=$(abspath $(BIN)) UNIT_DIR=$(abspath $(BUILD)/tests) tests/run

check-asan:
	LSAN_OPTIONS=suppressions=$(abspath tests/lsan.supp):print_suppressions=0 $(MAKE) BUILD=build/asan BIN=build/asan/bin OPT=-O1 \
	  SAN="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer" test

fuzz:
	scripts/fuzz

# The whole bad-input matrix (issue 12; the suite runs a sample of it): tests/badinput/.
badinput: all
	@BIN=$(abspath $(BIN)) TESTDATA=$(abspath tests/data) AVFACE_ROOT=$(CURDIR) \
	  BADINPUT_SAMPLE=0 bash tests/cmd/badinput.sh

bench: all
	scripts/bench

clean:
	rm -rf build bin

# The default face model (committed; data/README.md): `make face-model` rebuilds it.
ICT_DIR ?= ../shared/ict-face-model
face-model: $(BIN)/mlbuild
	$(BIN)/mlbuild --ict $(ICT_DIR) -o data/face.model
face-mediapipe-map: $(BIN)/mlcorrespond
	$(BIN)/mlcorrespond --model data/face.model -o data/face-mediapipe.map
	$(BIN)/mlcorrespond --refine-lips --model data/face.model -o data/face-mediapipe-lips.map
.PHONY: face-mediapipe-map
# The default audio-visual database (paper Sec. 4.2; not committed: ~250 MB): built from
# avsynth marker sessions and cathy's aligned speech by scripts/build-avdb (a few minutes).
# Always runs the script: it rebuilds what a changed acoustic or face model makes stale and
# exits at once when the database is up to date.
avdb:
	scripts/build-avdb
.PHONY: face-mediapipe-map avdb

.PHONY: all test check-asan fuzz badinput bench clean face-model
.SECONDARY:

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
