"""A malloc counter linked into the tests' C loops (no LD_PRELOAD needed).

``write_malloc_counter(folder)`` writes ``count.c``, which defines ``malloc`` (forwarding to
the real one through ``dlsym(RTLD_NEXT)``) and counts its calls in
``long itasc_mallocs``; a test's ``main`` declares ``extern long itasc_mallocs``, reads it
around the steps it checks, and links ``count.c`` with ``-ldl``.
"""

from __future__ import annotations

from pathlib import Path

_COUNTER = """\
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>
long itasc_mallocs = 0;
void *malloc(size_t n) {
    static void *(*real)(size_t) = 0;
    if (!real) real = (void *(*)(size_t))dlsym(RTLD_NEXT, "malloc");
    ++itasc_mallocs;
    return real(n);
}
"""


def write_malloc_counter(folder: Path) -> Path:
    """Write ``folder/count.c`` (the counter above) and return its path."""
    hook = folder / "count.c"
    hook.write_text(_COUNTER)
    return hook
