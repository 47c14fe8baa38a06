/* Semihosting, the cycle clock and the ddfsam_port hooks of the bare-metal port. */
#include "baremetal_port.h"

#include <string.h>

/* --- semihosting ------------------------------------------------------------------------------ */
enum {
  SYS_WRITE0 = 0x04,
  SYS_GET_CMDLINE = 0x15,
  SYS_EXIT = 0x18,
  SYS_EXIT_EXTENDED = 0x20,
  ADP_Stopped_ApplicationExit = 0x20026,
  ADP_Stopped_RunTimeErrorUnknown = 0x20023
};

static int semihost(int op, const void* arg) {
  register int r0 __asm("r0") = op;
  register const void* r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void ddfsam_bm_write0(const char* text) { (void)semihost(SYS_WRITE0, text); }

int ddfsam_bm_get_cmdline(char* buffer, int size) {
  struct {
    char* buffer;
    int size;
  } block = {buffer, size - 1};
  if (size < 2 || semihost(SYS_GET_CMDLINE, &block) != 0) return -1;
  if (block.size < 0 || block.size >= size) block.size = size - 1;
  buffer[block.size] = '\0';
  return block.size;
}

void ddfsam_bm_exit(int code) {
  const uint32_t block[2] = {ADP_Stopped_ApplicationExit, (uint32_t)code};
  (void)semihost(SYS_EXIT_EXTENDED, block);
  /* A host without SYS_EXIT_EXTENDED: plain SYS_EXIT says only success or failure. */
  (void)semihost(SYS_EXIT, (const void*)(uintptr_t)(code == 0 ? ADP_Stopped_ApplicationExit
                                                                 : ADP_Stopped_RunTimeErrorUnknown));
  for (;;) __asm volatile("wfi");
}

/* --- clock ------------------------------------------------------------------------------------ */
#define REG(address) (*(volatile uint32_t*)(address))
#define DEMCR REG(0xE000EDFCu)
#define DWT_CTRL REG(0xE0001000u)
#define DWT_CYCCNT REG(0xE0001004u)
#define SYST_CSR REG(0xE000E010u)
#define SYST_RVR REG(0xE000E014u)
#define SYST_CVR REG(0xE000E018u)

uint32_t ddfsam_bm_core_hz = 25000000u;
static int g_source = DDFSAM_BM_CLOCK_SYSTICK;
static volatile uint32_t g_systick_wraps = 0;
static uint32_t g_dwt_last = 0;
static uint64_t g_dwt_high = 0;

void SysTick_Handler(void) { ++g_systick_wraps; }

void ddfsam_bm_clock_init(void) {
  DEMCR |= 1u << 24; /* TRCENA: DWT and ITM on */
  if ((DWT_CTRL & (1u << 25)) == 0) { /* NOCYCCNT clear: there is a cycle counter */
    DWT_CYCCNT = 0;
    DWT_CTRL |= 1u; /* CYCCNTENA */
    for (volatile int i = 0; i < 64; ++i) {
    }
    if (DWT_CYCCNT != 0) {
      g_source = DDFSAM_BM_CLOCK_DWT;
      return;
    }
  }
  /* No counting DWT (QEMU): SysTick on the core clock, 24 bits, wraps counted by its interrupt. */
  g_source = DDFSAM_BM_CLOCK_SYSTICK;
  SYST_RVR = 0x00FFFFFFu;
  SYST_CVR = 0;
  SYST_CSR = 0x5u; /* CLKSOURCE core | ENABLE, no interrupt until the first reload happened */
  while (SYST_CVR == 0) {
  }
  REG(0xE000ED04u) = 1u << 25; /* ICSR.PENDSTCLR: forget a wrap of that first reload */
  g_systick_wraps = 0;
  SYST_CSR = 0x7u; /* ... | TICKINT */
}

int ddfsam_bm_clock_source(void) { return g_source; }

uint64_t ddfsam_bm_cycles(void) {
  if (g_source == DDFSAM_BM_CLOCK_DWT) {
    /* Extended by observation: call at least once per 2^32 cycles (20 s at 216 MHz). Not
     * reentrant (one main loop; never from an interrupt). */
    const uint32_t now = DWT_CYCCNT;
    if (now < g_dwt_last) g_dwt_high += 1ull << 32;
    g_dwt_last = now;
    return g_dwt_high | now;
  }
  uint32_t wraps, value;
  do {
    wraps = g_systick_wraps;
    value = SYST_CVR;
  } while (wraps != g_systick_wraps);
  return ((uint64_t)wraps << 24) + (0x00FFFFFFu - (value & 0x00FFFFFFu));
}

/* --- the port hooks ------------------------------------------------------------------------- */
uint64_t ddfsam_bm_now_us(void* context) {
  (void)context;
  return ddfsam_bm_cycles() / (ddfsam_bm_core_hz / 1000000u);
}

void ddfsam_bm_log(void* context, int level, const char* message) {
  (void)context;
  static const char* const names[] = {"error: ", "warn: ", "info: ", "debug: "};
  ddfsam_bm_write0(level >= 0 && level <= 3 ? names[level] : "log: ");
  ddfsam_bm_write0(message);
  ddfsam_bm_write0("\n");
}

void ddfsam_bm_assert_failed(void* context, const char* expression, const char* file, int line) {
  (void)context;
  char number[12];
  int n = 0;
  unsigned v = line > 0 ? (unsigned)line : 0u;
  do {
    number[n++] = (char)('0' + v % 10u);
    v /= 10u;
  } while (v != 0 && n < 11);
  char text[12];
  for (int i = 0; i < n; ++i) text[i] = number[n - 1 - i];
  text[n] = '\0';
  ddfsam_bm_write0("assertion failed: ");
  ddfsam_bm_write0(expression);
  ddfsam_bm_write0(" (");
  ddfsam_bm_write0(file);
  ddfsam_bm_write0(":");
  ddfsam_bm_write0(text);
  ddfsam_bm_write0(")\n");
  ddfsam_bm_exit(1);
}

void ddfsam_bm_port_init(ddfsam_port* port) {
  memset(port, 0, sizeof *port);
  port->now_us = ddfsam_bm_now_us;
  port->log = ddfsam_bm_log;
  port->assert_failed = ddfsam_bm_assert_failed;
}
