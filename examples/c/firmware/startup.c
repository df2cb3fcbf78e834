/*
 * Start-up for the C firmware on a Cortex-M4F without a C library: the vector table, the
 * reset handler (copy .data, zero .bss, enable the FPU, run main, report its status to the
 * host over semihosting) and the semihosting calls the firmware prints with.
 */
#include "semihosting.h"

#include <stdint.h>

extern uint32_t _data_load, _data_start, _data_end, _bss_start, _bss_end, _stack_top;
int main(void);

void reset_handler(void) {
    uint32_t *src = &_data_load;
    for (uint32_t *dst = &_data_start; dst < &_data_end;) *dst++ = *src++;
    for (uint32_t *dst = &_bss_start; dst < &_bss_end;) *dst++ = 0;
    /* CPACR: full access to the coprocessors 10 and 11 (the FPU). */
    *(volatile uint32_t *)0xE000ED88 |= 0xFu << 20;
    __asm volatile("dsb\n isb");
    semihosting_exit(main());
}

static void fault_handler(void) {
    semihosting_write("fault\n");
    semihosting_exit(1);
}

/* Initial stack pointer, reset, NMI, hard fault, memory management, bus and usage faults. */
__attribute__((section(".vectors"), used)) static void *const vectors[7] = {
    &_stack_top, reset_handler, fault_handler, fault_handler,
    fault_handler, fault_handler, fault_handler,
};

/* ARM semihosting: the operation in r0, its argument in r1, then BKPT 0xAB. */
static uint32_t semihosting_call(uint32_t op, const void *arg) {
    register uint32_t r0 __asm("r0") = op;
    register const void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

/* The host's standard output: SYS_OPEN of ":tt" for writing (mode 4), opened once. */
static uint32_t host_stdout(void) {
    static uint32_t handle;
    static int opened;
    if (!opened) {
        static const char name[] = ":tt";
        uint32_t block[3] = {(uint32_t)name, 4, sizeof name - 1};
        handle = semihosting_call(0x01, block);
        opened = 1;
    }
    return handle;
}

void semihosting_write(const char *text) {
    uint32_t length = 0;
    while (text[length]) length++;
    /* SYS_WRITE: handle, buffer, length. */
    uint32_t block[3] = {host_stdout(), (uint32_t)text, length};
    (void)semihosting_call(0x05, block);
}

void semihosting_exit(int status) {
    /* SYS_EXIT_EXTENDED: ADP_Stopped_ApplicationExit with the exit status. */
    uint32_t block[2] = {0x20026, (uint32_t)status};
    (void)semihosting_call(0x20, block);
    for (;;) {
    }
}
