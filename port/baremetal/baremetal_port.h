/* The bare-metal Cortex-M port (QEMU mps2-an500 and real Cortex-M7 boards): startup
 * (startup.c: vector table, FPU, .data/.bss, painted stack, argv from semihosting), ARM
 * semihosting calls, a cycle clock, and a ddfsam_port (port.h) with clock, log and assert filled
 * in; send/receive are the application's (its radio driver). Plain C, no heap, no newlib stdio.
 *
 * The clock: the DWT cycle counter (DWT_CYCCNT) when the core has one that counts (real M7
 * silicon); otherwise (QEMU 7.2 models no DWT) the SysTick timer on the core clock, extended to
 * 64 bits by its wrap interrupt. ddfsam_bm_clock_source() says which one is running. Cycles are
 * turned into microseconds at ddfsam_bm_core_hz (default 25 MHz, the mps2 boards' clock). Under
 * QEMU neither counts real cycles: SysTick follows QEMU's virtual clock (instruction counts
 * with -icount shift=0), so the figures compare runs, they are not a datasheet.
 */
#ifndef DDFSAM_PORT_BAREMETAL_PORT_H
#define DDFSAM_PORT_BAREMETAL_PORT_H

#include <stddef.h>
#include <stdint.h>

#include "ddfsam/port/port.h"

#ifdef __cplusplus
extern "C" {
#endif

/* --- semihosting (bkpt 0xAB; needs a debugger or qemu -semihosting-config enable=on) */
void ddfsam_bm_write0(const char* text);             /* SYS_WRITE0: text to the host console */
int ddfsam_bm_get_cmdline(char* buffer, int size);   /* SYS_GET_CMDLINE: length, or -1 */
void ddfsam_bm_exit(int code) __attribute__((noreturn)); /* SYS_EXIT_EXTENDED: qemu exits with code */

/* --- clock */
enum ddfsam_bm_clock { DDFSAM_BM_CLOCK_DWT = 0, DDFSAM_BM_CLOCK_SYSTICK = 1 };
extern uint32_t ddfsam_bm_core_hz;
void ddfsam_bm_clock_init(void);         /* called by the startup code before main */
int ddfsam_bm_clock_source(void);        /* enum ddfsam_bm_clock */
uint64_t ddfsam_bm_cycles(void);         /* monotonic, 64-bit */

/* --- stack: the startup code paints [__stack_limit, sp at reset - 64) with a pattern */
size_t ddfsam_bm_stack_size(void);       /* bytes reserved for the main stack */
size_t ddfsam_bm_stack_high_water(void); /* deepest use so far, bytes (scan of the paint) */

/* --- the port: now_us from the cycle clock, log and assert through semihosting;
 *     send/receive left null for the application to set. context is unused (NULL). */
void ddfsam_bm_port_init(ddfsam_port* port);
uint64_t ddfsam_bm_now_us(void* context);
void ddfsam_bm_log(void* context, int level, const char* message);
void ddfsam_bm_assert_failed(void* context, const char* expression, const char* file, int line)
    __attribute__((noreturn));

#ifdef __cplusplus
}
#endif

#endif /* DDFSAM_PORT_BAREMETAL_PORT_H */
