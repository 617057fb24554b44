# A C project finding an installed nuc through pkg-config:
#   PKG_CONFIG_PATH=/opt/nuc/lib/pkgconfig make -C examples/consumer_pkgconfig
# builds `consumer` against libnuc.so and `consumer_static` against libnuc.a
# (pkg-config --static adds the C++ runtime that libnuc.a needs).
CC ?= cc
CFLAGS += -std=c99 -Wall -Wextra -pedantic $(shell pkg-config --cflags nuc)
LIBDIR := $(shell pkg-config --variable=libdir nuc)

all: consumer consumer_static

consumer: main.c
	$(CC) $(CFLAGS) $< -o $@ $(shell pkg-config --libs nuc) -Wl,-rpath,$(LIBDIR)

consumer_static: main.c
	$(CC) $(CFLAGS) $< -o $@ $(LIBDIR)/libnuc.a $(shell pkg-config --static --libs-only-l nuc | sed 's/-lnuc//')

clean:
	rm -f consumer consumer_static

.PHONY: all clean
