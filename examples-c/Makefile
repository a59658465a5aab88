# Builds the dam-break example against an installed mdbc_isph (found with pkg-config) or against
# explicit MDBC_INCLUDE_DIR and MDBC_LIB_DIR (a cargo target directory, for instance):
#   make                      # both programs, with pkg-config
#   make MDBC_INCLUDE_DIR=../include MDBC_LIB_DIR=../target/release
# dambreak-shared links libmdbc_isph.so, dambreak-static libmdbc_isph.a.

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

all: $(OUT)/dambreak-shared $(OUT)/dambreak-static

$(OUT)/dambreak-shared: dambreak.c
	@mkdir -p $(OUT)
	$(CC) $(CFLAGS) $(MDBC_CFLAGS) -o $@ $< $(MDBC_LIBS) -lm

$(OUT)/dambreak-static: dambreak.c
	@mkdir -p $(OUT)
	$(CC) $(CFLAGS) $(MDBC_CFLAGS) -o $@ $< $(MDBC_STATIC) $(STATIC_DEPS)

clean:
	rm -f $(OUT)/dambreak-shared $(OUT)/dambreak-static

.PHONY: all clean
