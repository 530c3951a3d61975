# primo from C: `make run MODEL=FILE` builds libprimo (cargo) and this program and runs it;
# `make check MODEL=FILE` runs it under valgrind (no leak, no invalid access); `make bench`
# times what `primo bench --outputs local` times, through the C API.
ROOT := $(abspath ../..)
MODEL ?= $(ROOT)/data/sample_walk.primo.json
# A relative MODEL is relative to where make was called from (`make -C examples/c`).
MODEL_FILE := $(if $(filter /%,$(MODEL)),$(MODEL),$(PWD)/$(MODEL))
TARGET_DIR ?= $(ROOT)/target
LIB := $(TARGET_DIR)/release/libprimo_capi.a
CC ?= cc
CFLAGS ?= -O2 -g -Wall -Wextra -std=c11
LDLIBS := -lpthread -ldl -lm

.PHONY: run check bench lib clean
CXX ?= c++

run: example
	./example $(MODEL_FILE)

check: example
	valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
		./example $(MODEL_FILE) $(CHECK_CHARACTERS) $(CHECK_SECONDS)

CHECK_CHARACTERS ?= 1000
CHECK_SECONDS ?= 10

# What `primo bench --characters N --outputs local` times, through the C API.
CHARACTERS ?= 10000
bench: bench-example
	./bench-example $(MODEL_FILE) $(CHARACTERS)

lib:
	cargo build --release -p primo-capi --manifest-path $(ROOT)/Cargo.toml

example: main.c $(ROOT)/crates/primo-capi/include/primo.h lib
	$(CC) $(CFLAGS) -I$(ROOT)/crates/primo-capi/include main.c -o example $(LIB) $(LDLIBS)

bench-example: bench.c $(ROOT)/crates/primo-capi/include/primo.h lib
	$(CC) $(CFLAGS) -I$(ROOT)/crates/primo-capi/include bench.c -o bench-example $(LIB) $(LDLIBS)

# primo.hpp, the header-only C++ wrapper.
wrapper: wrapper.cpp $(ROOT)/crates/primo-capi/include/primo.hpp lib
	$(CXX) -O2 -std=c++17 -Wall -Wextra -I$(ROOT)/crates/primo-capi/include wrapper.cpp -o wrapper $(LIB) $(LDLIBS)

clean:
	rm -f example bench-example wrapper
