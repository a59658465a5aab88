# Builds the Fortran dam-break example: compiles the module source
# bindings/fortran/mdbc_isph.f90 (or the installed one) and links libmdbc_isph.
#   make                      # with pkg-config (installed library and module source)
#   make MDBC_MODULE_SRC=../bindings/fortran/mdbc_isph.f90 MDBC_LIB_DIR=../target/release

ifeq ($(origin FC),default)
FC = gfortran
endif
FFLAGS ?= -std=f2008 -Wall -O2 -g
PKG_CONFIG ?= pkg-config
OUT ?= .

ifdef MDBC_LIB_DIR
MDBC_LIBS = -L$(MDBC_LIB_DIR) -lmdbc_isph -Wl,-rpath,$(abspath $(MDBC_LIB_DIR))
else
MDBC_MODULE_SRC ?= $(shell $(PKG_CONFIG) --variable=fortran_module_src mdbc_isph)
MDBC_LIBS = $(shell $(PKG_CONFIG) --libs mdbc_isph) -Wl,-rpath,$(shell $(PKG_CONFIG) --variable=libdir mdbc_isph)
endif

all: $(OUT)/dambreak-fortran

$(OUT)/mdbc_isph.o: $(MDBC_MODULE_SRC)
	@mkdir -p $(OUT)
	$(FC) $(FFLAGS) -J$(OUT) -c -o $@ $<

$(OUT)/dambreak-fortran: dambreak.f90 $(OUT)/mdbc_isph.o
	$(FC) $(FFLAGS) -I$(OUT) -o $@ $< $(OUT)/mdbc_isph.o $(MDBC_LIBS)

clean:
	rm -f $(OUT)/dambreak-fortran $(OUT)/mdbc_isph.o $(OUT)/mdbc_isph.mod

.PHONY: all clean
