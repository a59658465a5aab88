# Builds the C programs against an installed mdbc_isph (found with pkg-config) or against
# explicit MDBC_INCLUDE_DIR and MDBC_LIB_DIR (a cargo target directory, for instance):
#   make                      # every program, with pkg-config
#   make MDBC_INCLUDE_DIR=../include MDBC_LIB_DIR=../target/release
# PROG-shared links libmdbc_isph.so, PROG-static libmdbc_isph.a, for PROG in
#   dambreak   the dam break of Lobovsky et al. (2014)
#   coupling   a host loop driving a paddle and reading back the force on it
#   api_test   every function of the C interface, with bad input for each
#   soak       10^4 handles created and freed, then a 1000-step run (for memory checkers)

CC ?= cc
CFLAGS ?= -std=c11 -O2 -g -Wall -Wextra -Wpedantic -Werror
PKG_CONFIG ?= pkg-config
OUT ?= .

ifdef MDBC_LIB_DIR
MDBC_CFLAGS = -I$(MDBC_INCLUDE_DIR)
MDBC_LIBS = -L$(MDBC_LIB_DIR) -lmdbc_isph -Wl,-rpath,$(abspath $(MDBC_LIB_DIR))
MDBC_STATIC = $(MDBC_LIB_DIR)/libmdbc_isph.a
else
MDBC_CFLAGS = $(shell $(PKG_CONFIG) --cflags mdbc_isph)
MDBC_LIBS = $(shell $(PKG_CONFIG) --libs mdbc_isph) -Wl,-rpath,$(shell $(PKG_CONFIG) --variable=libdir mdbc_isph)
MDBC_STATIC = $(shell $(PKG_CONFIG) --variable=libdir mdbc_isph)/libmdbc_isph.a
endif
# What the Rust standard library needs from the system when linked statically.
STATIC_DEPS = -lpthread -ldl -lm -lgcc_s -lc

PROGRAMS = dambreak coupling api_test soak
BINARIES = $(foreach p,$(PROGRAMS),$(OUT)/$(p)-shared $(OUT)/$(p)-static)

all: $(BINARIES)

$(OUT)/%-shared: %.c
	@mkdir -p $(OUT)
	$(CC) $(CFLAGS) $(MDBC_CFLAGS) -o $@ $< $(MDBC_LIBS) -lm

$(OUT)/%-static: %.c
	@mkdir -p $(OUT)
	$(CC) $(CFLAGS) $(MDBC_CFLAGS) -o $@ $< $(MDBC_STATIC) $(STATIC_DEPS)

clean:
	rm -f $(BINARIES)

.PHONY: all clean
