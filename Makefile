# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig - plain, non-recursive Makefile.  Objects go under build/.
#   make          build flexrigd and flexrig
#   make check    every test (installs missing Debian packages first)
#   make demo     the paper's experiment
#   make bench    benchmarks (not tests)
#   make install  binaries, systemd units, configs, man pages, the plugin header
#                 and examples (PREFIX, DESTDIR);
#                 make uninstall removes them (docs/service.md)
#   make deb      the Debian package, build/deb/flexrig_VERSION_ARCH.deb
#   NODEPS=1      install no Debian packages (a package build: Build-Depends)
#   V=1           show the commands; CI=1 adds -Werror; SANITIZE=1 ASan+UBSan

CC      ?= cc
CFLAGS  ?= -O2 -g
# Messages go into fixed buffers on purpose (no allocation on error paths):
# a truncated message is accepted, so -Wformat-truncation is off.
WARN    := -Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes \
           -Wpointer-arith -Wformat=2 -Wno-unused-parameter -Wno-format-truncation
ifneq ($(CI),)
WARN    += -Werror
endif
ifneq ($(SANITIZE),)
CFLAGS  += -fsanitize=address,undefined -fno-omit-frame-pointer
LDFLAGS += -fsanitize=address,undefined
endif
CPPFLAGS += -I. -D_GNU_SOURCE -MMD -MP
# The library's libraries, once, in link order: the binaries link those
# between the two switches statically, libmodelref.so all of them shared.
# What is static, the order and why: docs/performance.md, "Linking".
LINK_STATIC  := -Wl,-Bstatic
LINK_DYNAMIC := -Wl,-Bdynamic
LIB_LDLIBS   := -lyaml -ljansson $(LINK_STATIC) -lgsl -lgslcblas -lslicot -llapack -lblas \
                $(LINK_DYNAMIC) -lfftw3 -lm
LDLIBS  := $(LIB_LDLIBS) -lpthread
# SANITIZE=1 builds into build-san/, binaries included, so that its
# objects never mix with the plain build's (tests/run.sh runs the suite
# on whichever build it is given).
ifneq ($(SANITIZE),)
B       := build-san
BIN     := $(B)
else
B       := build
BIN     := .
endif
PREFIX  ?= /usr/local

# The one version: the file VERSION.  $(B)/gen/version.h carries it into
# the binaries (FLEXRIG_VERSION); tools/install.sh into the man pages, make
# deb into the package (debian/changelog is written from NEWS.md).
VERSION := $(shell cat VERSION)
VERSION_H := $(B)/gen/version.h
CPPFLAGS += -I$(B)/gen

ifeq ($(V),)
Q = @
E = @printf '  %-6s %s\n'
else
Q =
E = @true
endif

# The project's library: every room but the two mains, the HTTP server,
# the HAL and what needs an optional library (flexrig web, flexrig export).
# The rooms (README.md, "Source layout"): config, model, hal, daemon
# (flexrigd), analysis (offline work on runs), cli (flexrig), web.
EXPORT_SRC := analysis/export.c analysis/exportin.c analysis/h5write.c analysis/h5tree.c \
              cli/cmd_export.c
LIB_SRC := $(wildcard config/*.c model/*.c) \
           $(filter-out daemon/flexrigd.c,$(wildcard daemon/*.c)) \
           $(filter-out cli/flexrig.c $(EXPORT_SRC),$(wildcard analysis/*.c cli/*.c)) \
           $(filter-out web/web.c web/webconn.c web/webreq.c web/metrics.c,$(wildcard web/*.c))
LIB_OBJ := $(LIB_SRC:%.c=$(B)/%.o)
LIB     := $(B)/libflexrig.a
# HAL backends are linked as objects, not from the archive: hal.c finds
# them through weak references, which would not pull them out of it.
HAL_SRC := hal/hal.c hal/sim.c hal/canframe.c hal/runcsv.c hal/runcols.c hal/replay.c
HAL_OBJ = $(HAL_SRC:%.c=$(B)/%.o)

UNIT_SRC := $(wildcard tests/unit/*.c)
UNIT_OBJ := $(UNIT_SRC:%.c=$(B)/%.o)
BENCH_SRC := $(wildcard tests/bench/*.c)
BENCH_BIN := $(BENCH_SRC:tests/bench/%.c=$(B)/bench/%)

DEPS_OK := $(B)/.deps-ok

# The example control plugins (examples/controllers/, docs/controllers.md),
# built as a user builds one: against the public header alone (with the
# build's flags, Debian's hardening among them; never sanitized: a
# plugin is loaded into whichever flexrigd names it).
PLUGIN_SRC := $(wildcard examples/controllers/*.c)
PLUGIN_SO  := $(PLUGIN_SRC:examples/controllers/%.c=$(B)/examples/controllers/%.so)

.PHONY: all check demo bench deps clean
all: $(BIN)/flexrigd $(BIN)/flexrig $(PLUGIN_SO)

# Backends whose library or headers are missing are left out (hal.c finds
# them through weak symbols).  Decided once the packages are installed:
# make re-reads this Makefile after it has made $(B)/backends.mk.
ifneq ($(MAKECMDGOALS),clean)
-include $(B)/backends.mk
endif
$(B)/backends.mk: $(DEPS_OK)
	$(Q){ test -e /usr/include/comedilib.h && echo 'HAVE_COMEDI := 1'; \
	      test -e /usr/include/linux/can/raw.h && echo 'HAVE_CAN := 1'; \
	      test -e /usr/include/microhttpd.h && command -v npm >/dev/null && \
	      command -v node >/dev/null && echo 'HAVE_WEB := 1'; \
	      pkg-config --exists hdf5 2>/dev/null && echo 'HAVE_HDF5 := 1'; true; } >$@
ifneq ($(HAVE_COMEDI),)
HAL_SRC += hal/comedi.c
LDLIBS  += -lcomedi
endif
ifneq ($(HAVE_CAN),)
HAL_SRC += hal/can.c
endif

# flexrig web (web/web.c, libmicrohttpd; flexrigd does not link it) and
# its page: npm ci from web/package-lock.json into $(B)/npm, esbuild bundles
# web/src, web/embed.js makes the bundle C arrays.  Without libmicrohttpd
# or npm the command is left out (flexrig.c references it weakly).  The
# library is not linked but opened by web/mhd.c (docs/performance.md, "Linking").
ifneq ($(HAVE_WEB),)
NPM_DIR  := $(B)/npm
WEB_OBJ  := $(B)/web/web.o $(B)/web/webconn.o $(B)/web/webreq.o $(B)/web/assets.o $(B)/web/metrics.o $(B)/web/mhd.o
WEB_LIBS :=
endif

# flexrig export (EXPORT_SRC): libhdf5, Debian's
# serial build (headers under /usr/include/hdf5/serial, found by
# pkg-config), statically and into flexrig only (docs/performance.md,
# "Linking").  Without libhdf5 the command is left out (flexrig.c
# references it weakly).
ifneq ($(HAVE_HDF5),)
HDF5_CFLAGS := $(shell pkg-config --cflags hdf5)
HDF5_LIBS   := $(shell pkg-config --libs-only-L hdf5) -Wl,-Bstatic -lhdf5 -Wl,-Bdynamic \
               -Wl,--as-needed -lsz -lz -lcurl -lcrypto -ldl -lm -Wl,--no-as-needed
EXPORT_OBJ  := $(EXPORT_SRC:%.c=$(B)/%.o)
$(EXPORT_OBJ): CPPFLAGS += $(HDF5_CFLAGS)
endif

# Missing Debian packages are installed (as root) or named (otherwise).
deps: $(DEPS_OK)
$(DEPS_OK): tools/apt-packages.txt tools/deps.sh
	$(Q)mkdir -p $(B)
	$(Q)$(if $(NODEPS),true,sh tools/deps.sh)
	$(Q)touch $@

# rewritten only when the version changes, so nothing rebuilds otherwise
$(VERSION_H): VERSION
	$(Q)mkdir -p $(dir $@)
	$(Q)printf '/* generated from VERSION by the Makefile */\n#define FLEXRIG_VERSION "%s"\n' \
		'$(VERSION)' >$@.tmp
	$(Q)cmp -s $@.tmp $@ && rm -f $@.tmp || mv $@.tmp $@

$(B)/%.o: %.c | $(DEPS_OK) $(VERSION_H)
	$(E) CC $<
	$(Q)mkdir -p $(dir $@)
	$(Q)$(CC) $(CPPFLAGS) $(CFLAGS) $(WARN) -c -o $@ $<

$(LIB): $(LIB_OBJ)
	$(E) AR $@
	$(Q)rm -f $@ && ar rcs $@ $^

$(BIN)/flexrigd: $(B)/daemon/flexrigd.o $(HAL_OBJ) $(LIB)
	$(E) LD $@
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

$(BIN)/flexrig: $(B)/cli/flexrig.o $(HAL_OBJ) $(WEB_OBJ) $(EXPORT_OBJ) $(LIB)
	$(E) LD $@
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS) $(WEB_LIBS) $(HDF5_LIBS)

ifneq ($(HAVE_WEB),)
$(NPM_DIR)/.ok: web/package.json web/package-lock.json | $(DEPS_OK)
	$(E) NPM "ci ($(NPM_DIR))"
	$(Q)rm -rf $(NPM_DIR) && mkdir -p $(NPM_DIR)
	$(Q)cp web/package.json web/package-lock.json $(NPM_DIR)/
	$(Q)cd $(NPM_DIR) && npm ci --ignore-scripts --no-audit --no-fund --loglevel=error >/dev/null
	$(Q)touch $@

$(B)/web/app.js: $(wildcard web/src/*.js web/src/*.css) $(NPM_DIR)/.ok
	$(E) BUNDLE $@
	$(Q)mkdir -p $(dir $@)
	$(Q)NODE_PATH=$(NPM_DIR)/node_modules $(NPM_DIR)/node_modules/.bin/esbuild web/src/app.js \
		--bundle --minify --target=es2020 --log-level=warning --outfile=$@

$(B)/web/assets.c: web/embed.js web/src/index.html $(B)/web/app.js
	$(E) EMBED $@
	$(Q)node web/embed.js $@ /=web/src/index.html /app.js=$(B)/web/app.js \
		/app.css=$(B)/web/app.css

$(B)/web/assets.o: $(B)/web/assets.c
	$(E) CC $<
	$(Q)$(CC) $(CPPFLAGS) $(CFLAGS) $(WARN) -c -o $@ $<
endif

$(B)/tests/unit-tests: $(UNIT_OBJ) $(HAL_OBJ) $(LIB)
	$(E) LD $@
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

$(B)/bench/%: $(B)/tests/bench/%.o $(HAL_OBJ) $(LIB)
	$(E) LD $@
	$(Q)mkdir -p $(dir $@)
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

# Programs the shell tests drive (load generators and the like).
TOOL_SRC := $(wildcard tests/tools/*.c)
TOOL_BIN := $(TOOL_SRC:tests/tools/%.c=$(B)/tools/%)
$(B)/tools/%: $(B)/tests/tools/%.o $(HAL_OBJ) $(LIB)
	$(E) LD $@
	$(Q)mkdir -p $(dir $@)
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

$(B)/examples/controllers/%.so: examples/controllers/%.c include/flexrig/controller.h | $(DEPS_OK)
	$(E) CC $@
	$(Q)mkdir -p $(dir $@)
	$(Q)$(CC) $(filter-out -fsanitize%,$(CFLAGS) $(LDFLAGS)) $(WARN) -fPIC -shared \
		-Iinclude/flexrig -o $@ $<

# The tests' LD_PRELOAD library (tests/preload/): counts a thread's heap
# calls, makes the Nth allocation, open or read fail.  Never sanitized: it
# sits in front of ASan's allocator.
PRELOAD := $(B)/preload/libinterpose.so
$(PRELOAD): tests/preload/interpose.c tests/preload/interpose.h | $(DEPS_OK)
	$(E) CC $@
	$(Q)mkdir -p $(dir $@)
	$(Q)$(CC) $(filter-out -MMD -MP,$(CPPFLAGS)) -O2 -g $(WARN) -fPIC -shared \
		-fvisibility=hidden -Wl,-soname,libinterpose.so -o $@ $< -ldl

# libFuzzer harnesses (tests/fuzz/): clang with ASan and UBSan, with objects
# of their own under $(B)/fuzz/.  make fuzz runs each for FUZZ_SECONDS;
# make check runs each for a few seconds (tests/meta/fuzz.sh), except under
# SANITIZE=1: they are sanitized builds already.
FUZZ_CC      ?= clang
FUZZ_FLAGS   := -g -O1 -fno-omit-frame-pointer -fsanitize=address,undefined
FUZZ_SRC     := $(wildcard tests/fuzz/fuzz_*.c)
FUZZ_BIN     := $(FUZZ_SRC:tests/fuzz/%.c=$(B)/fuzz/%)
FUZZ_OBJ      = $(patsubst %.c,$(B)/fuzz/obj/%.o,$(LIB_SRC) \
		$(filter-out hal/comedi.c hal/can.c,$(HAL_SRC)))
FUZZ_SECONDS ?= 60
$(B)/fuzz/obj/%.o: %.c | $(DEPS_OK) $(VERSION_H)
	$(E) FUZZCC $<
	$(Q)mkdir -p $(dir $@)
	$(Q)$(FUZZ_CC) $(CPPFLAGS) $(FUZZ_FLAGS) -fsanitize=fuzzer-no-link -c -o $@ $<
.PRECIOUS: $(B)/fuzz/obj/%.o
$(B)/fuzz/libflexrig.a: $(FUZZ_OBJ)
	$(E) AR $@
	$(Q)rm -f $@ && ar rcs $@ $^
$(B)/fuzz/fuzz_%: $(B)/fuzz/obj/tests/fuzz/fuzz_%.o $(B)/fuzz/libflexrig.a
	$(E) LD $@
	$(Q)$(FUZZ_CC) $(FUZZ_FLAGS) -fsanitize=fuzzer -o $@ $^ $(LDLIBS)
.PHONY: fuzz
fuzz: $(FUZZ_BIN)
	$(Q)sh tests/fuzz/run.sh $(B) $(FUZZ_SECONDS)
ifeq ($(SANITIZE),)
CHECK_FUZZ := $(FUZZ_BIN)
endif

check: all $(B)/tests/unit-tests $(TOOL_BIN) $(PRELOAD) $(CHECK_FUZZ) $(B)/bench/libmodelref.so
	$(Q)sh tests/run.sh $(B)

demo: all
	$(Q)sh tools/demo.sh

# make bench's SciPy reference (tests/bench/scipy/): the observer model's
# state derivative as a shared object that solve_ivp.py loads with ctypes,
# built from the same sources with -fPIC, its libraries shared
# (docs/performance.md, "Linking"); bench_process runs it, and make check's
# tests/python/test_model_np.py checks the NumPy transcription against it.
REF_SRC := tests/bench/scipy/model_ref.c $(wildcard config/*.c model/*.c) daemon/profile.c
REF_HDR := $(wildcard config/*.h model/*.h) daemon/profile.h
$(B)/bench/libmodelref.so: $(REF_SRC) $(REF_HDR) | $(DEPS_OK)
	$(E) CC $@
	$(Q)mkdir -p $(dir $@)
	$(Q)$(CC) $(filter-out -MMD -MP,$(CPPFLAGS)) -O2 $(WARN) -fPIC -shared -Wl,--no-undefined \
		-o $@ $(REF_SRC) $(filter-out $(LINK_STATIC) $(LINK_DYNAMIC),$(LIB_LDLIBS))

bench: all $(BENCH_BIN) $(TOOL_BIN) $(B)/bench/libmodelref.so
	$(Q)for b in $(BENCH_BIN); do $$b $(B) || exit 1; done
	$(Q)sh tests/bench/socket-load.sh $(B)
	$(Q)sh tests/bench/timing.sh $(B)
	$(Q)sh tests/bench/footprint.sh $(B)
	$(Q)sh tests/bench/commission.sh $(B)
	$(Q)sh tests/vm/bench.sh $(B)

# Install: every path below takes DESTDIR in front.  systemd's files go
# under $(PREFIX)/lib, which systemd, sysusers, tmpfiles and udev all read
# (/usr/local/lib/... for the default PREFIX); config stays in /etc.
BINDIR       ?= $(PREFIX)/bin
MANDIR       ?= $(PREFIX)/share/man
DOCDIR       ?= $(PREFIX)/share/doc/flexrig
SYSCONFDIR   ?= /etc
SYSTEMDLIB   ?= $(PREFIX)/lib
UNITDIR      ?= $(SYSTEMDLIB)/systemd/system
SYSUSERSDIR  ?= $(SYSTEMDLIB)/sysusers.d
TMPFILESDIR  ?= $(SYSTEMDLIB)/tmpfiles.d
UDEVRULESDIR ?= $(SYSTEMDLIB)/udev/rules.d
INCLUDEDIR   ?= $(PREFIX)/include
PLUGINDIR    ?= $(PREFIX)/lib/flexrig/controllers
INSTALL_ENV = DESTDIR='$(DESTDIR)' PREFIX='$(PREFIX)' BINSRC='$(BIN)' BINDIR='$(BINDIR)' MANDIR='$(MANDIR)' \
	INCLUDEDIR='$(INCLUDEDIR)' PLUGINDIR='$(PLUGINDIR)' PLUGINSRC='$(B)/examples/controllers' \
	DOCDIR='$(DOCDIR)' SYSCONFDIR='$(SYSCONFDIR)' UNITDIR='$(UNITDIR)' \
	SYSUSERSDIR='$(SYSUSERSDIR)' TMPFILESDIR='$(TMPFILESDIR)' UDEVRULESDIR='$(UDEVRULESDIR)'
.PHONY: install uninstall
install: all
	$(Q)$(INSTALL_ENV) sh tools/install.sh install
uninstall: all
	$(Q)$(INSTALL_ENV) sh tools/install.sh uninstall

# The Debian package (debian/, tools/deb.sh): dpkg-buildpackage in a copy
# of the tree under $(B)/deb/src, whose own build/ is kept between runs.
.PHONY: deb
deb: $(DEPS_OK)
	$(Q)sh tools/deb.sh $(B)

# tools/calibrate.c: the presets' drive gains and switching time, from the paper
$(B)/repro/calibrate: $(B)/tools/calibrate.o $(LIB)
	$(E) LD $@
	$(Q)mkdir -p $(dir $@)
	$(Q)$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

# make reproduce: docs/reproduction.md's tables and figures, regenerated from
# the presets (tools/reproduce.sh; the pages themselves go to $(B)/reproduce/)
.PHONY: reproduce
reproduce: all $(B)/repro/calibrate
	$(Q)sh tools/reproduce.sh $(B)

clean:
	rm -rf $(B) flexrigd flexrig

-include $(shell find $(B) \( -path '$(B)/vm' -o -path '$(B)/deb' \) -prune -o -name '*.d' -type f -print 2>/dev/null)
