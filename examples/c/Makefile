# primo from C: `make run MODEL=FILE` builds libprimo (cargo) and this program and runs it;
# `make check MODEL=FILE` runs it under valgrind (no leak, no invalid access).
ROOT := $(abspath ../..)
MODEL ?= $(ROOT)/data/sample_walk.primo.json
TARGET_DIR ?= $(ROOT)/target
LIB := $(TARGET_DIR)/release/libprimo_capi.a
CC ?= cc
CFLAGS ?= -O2 -g -Wall -Wextra -std=c11
LDLIBS := -lpthread -ldl -lm

.PHONY: run check lib clean

run: example
	./example $(MODEL)

check: example
	valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
		./example $(MODEL) $(CHECK_CHARACTERS) $(CHECK_SECONDS)

CHECK_CHARACTERS ?= 1000
CHECK_SECONDS ?= 10

lib:
	cargo build --release -p primo-capi --manifest-path $(ROOT)/Cargo.toml

example: main.c $(ROOT)/crates/primo-capi/include/primo.h lib
	$(CC) $(CFLAGS) -I$(ROOT)/crates/primo-capi/include main.c -o example $(LIB) $(LDLIBS)

clean:
	rm -f example
