/* malloc_count.c: LD_PRELOAD counter of malloc/calloc/realloc/free calls.
 *
 *   gcc -O2 -shared -fPIC benchmarks/malloc_count.c -o malloc_count.so -ldl
 *   LD_PRELOAD=./malloc_count.so ./harness malloc ...
 *
 * The harness finds malloc_count_get / malloc_count_reset with dlsym(RTLD_DEFAULT) and
 * reads the counters around its timed loop.  calloc is served from a static arena while
 * dlsym itself is resolving the real functions (glibc's dlsym may call calloc). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>

static void *(*real_malloc)(size_t);
static void *(*real_calloc)(size_t, size_t);
static void *(*real_realloc)(void *, size_t);
static void (*real_free)(void *);
static volatile long counts[4];
static int resolving;
static char arena[1 << 16];
static size_t arena_used;

static void resolve(void) {
    if (real_malloc || resolving) return;
    resolving = 1;
    real_malloc = (void *(*)(size_t))dlsym(RTLD_NEXT, "malloc");
    real_calloc = (void *(*)(size_t, size_t))dlsym(RTLD_NEXT, "calloc");
    real_realloc = (void *(*)(void *, size_t))dlsym(RTLD_NEXT, "realloc");
    real_free = (void (*)(void *))dlsym(RTLD_NEXT, "free");
    resolving = 0;
}

long malloc_count_get(int which) { return (which >= 0 && which < 4) ? counts[which] : -1; }
void malloc_count_reset(void) { counts[0] = counts[1] = counts[2] = counts[3] = 0; }

void *malloc(size_t n) {
    resolve();
    ++counts[0];
    return real_malloc(n);
}

void *calloc(size_t a, size_t b) {
    resolve();
    if (!real_calloc) {
        /* during dlsym: a zeroed static block */
        size_t n = (a * b + 15) & ~(size_t)15;
        void *p;
        if (arena_used + n > sizeof(arena)) return 0;
        p = arena + arena_used;
        arena_used += n;
        return p;
    }
    ++counts[1];
    return real_calloc(a, b);
}

void *realloc(void *p, size_t n) {
    resolve();
    ++counts[2];
    return real_realloc(p, n);
}

void free(void *p) {
    if ((char *)p >= arena && (char *)p < arena + sizeof(arena)) return;
    resolve();
    ++counts[3];
    if (real_free) real_free(p);
}
