/* Semihosting output and exit for the C firmware (startup.c). */
#ifndef SEMIHOSTING_H
#define SEMIHOSTING_H

/* Writes a NUL-terminated string to the host's console. */
void semihosting_write(const char *text);
/* Ends the emulation with an exit status. */
void semihosting_exit(int status) __attribute__((noreturn));

#endif
