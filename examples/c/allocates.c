/*
 * The control of no_malloc.c: a program that allocates, linked with it, must exit with
 * status 3 (so the harness is shown to catch an allocation).
 */
#include <stdlib.h>

int main(void) {
    /* volatile: the compiler may not elide the call. */
    void *volatile p = malloc(16);
    free(p);
    return 0;
}
