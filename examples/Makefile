# Build embed_loop.c against a generated controller:
#   make -C examples CTL_DIR=/abs/path/to/out CTL_NAME=arm3
CTL_DIR ?= out
CTL_NAME ?= arm3
CTL_UNAME ?= $(shell echo $(CTL_NAME) | tr a-z A-Z)
CC ?= gcc
CFLAGS ?= -std=c99 -Wall -Wextra -Werror -O2

embed_loop: embed_loop.c
	$(CC) $(CFLAGS) -DCTL_HEADER='"$(CTL_NAME).h"' -DCTL_NAME=$(CTL_NAME) -DCTL_UNAME=$(CTL_UNAME) \
	  -I $(CTL_DIR) embed_loop.c -L $(CTL_DIR) -l$(CTL_NAME) -Wl,-rpath,$(CTL_DIR) -lm -o $@

clean:
	rm -f embed_loop
