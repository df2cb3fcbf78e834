/*
 * Linked into a second build of step_loop: every allocation function fails (returns NULL)
 * from before main to the exit, and a call to any of them makes the program exit with
 * status 3. So the run shows that neither the C API nor anything it calls allocates.
 * glibc only (before arming, calls are forwarded to glibc's own allocator).
 */
#include <errno.h>
#include <stddef.h>
#include <unistd.h>

extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
extern void *__libc_memalign(size_t, size_t);
extern void __libc_free(void *);

static int armed;
static unsigned long calls;

__attribute__((constructor)) static void arm(void) { armed = 1; }

__attribute__((destructor)) static void report(void) {
    if (calls != 0) {
        static const char msg[] = "no_malloc: an allocation function was called\n";
        (void)write(2, msg, sizeof msg - 1);
        _exit(3);
    }
}

static void *refuse(void) {
    calls++;
    errno = ENOMEM;
    return NULL;
}

void *malloc(size_t n) { return armed ? refuse() : __libc_malloc(n); }
void *calloc(size_t n, size_t m) { return armed ? refuse() : __libc_calloc(n, m); }
void *realloc(void *p, size_t n) { return armed ? refuse() : __libc_realloc(p, n); }
void *memalign(size_t a, size_t n) { return armed ? refuse() : __libc_memalign(a, n); }
void *aligned_alloc(size_t a, size_t n) { return armed ? refuse() : __libc_memalign(a, n); }
int posix_memalign(void **p, size_t a, size_t n) {
    if (armed) {
        calls++;
        return ENOMEM;
    }
    *p = __libc_memalign(a, n);
    return *p ? 0 : ENOMEM;
}
void free(void *p) {
    /* Freeing what was allocated before arming is harmless; count nothing. */
    if (p) __libc_free(p);
}
