/* Startup for Cortex-M7 (mps2-an500 under QEMU, or any M7 board with this memory layout):
 * vector table, Reset_Handler (FPU on, .data copied, .bss zeroed, main stack painted, clock
 * started, static constructors, argv from semihosting SYS_GET_CMDLINE, exit(main())), fault
 * handlers that report through semihosting and exit 1, and the few newlib hooks a program built
 * with -nostartfiles needs (_init, _fini, __dso_handle, abort, __assert_func, _exit). No heap:
 * _sbrk is deliberately not defined, so anything that pulls in malloc fails to link. */
#include <stdint.h>
#include <string.h>

#include "baremetal_port.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, __stack_limit, _estack;
extern void __libc_init_array(void);
extern int main(int argc, char** argv);

#define STACK_PAINT 0xC5C5C5C5u

void Reset_Handler(void) __attribute__((noreturn));
void Default_Handler(void);
void HardFault_Handler(void);
void MemManage_Handler(void);
void BusFault_Handler(void);
void UsageFault_Handler(void);
void SysTick_Handler(void);

/* Cortex-M system vectors; the board's interrupts are not used. */
__attribute__((section(".isr_vector"), used)) void (*const g_vectors[16])(void) = {
    (void (*)(void))(&_estack),  /* initial main stack pointer */
    Reset_Handler,
    Default_Handler,    /* NMI */
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    0, 0, 0, 0,
    Default_Handler,    /* SVCall */
    Default_Handler,    /* DebugMonitor */
    0,
    Default_Handler,    /* PendSV */
    SysTick_Handler,
};

static void fault(const char* what) {
  ddfsam_bm_write0("fault: ");
  ddfsam_bm_write0(what);
  ddfsam_bm_write0("\n");
  ddfsam_bm_exit(1);
}
void Default_Handler(void) { fault("unexpected exception"); }
void HardFault_Handler(void) { fault("HardFault"); }
void MemManage_Handler(void) { fault("MemManage"); }
void BusFault_Handler(void) { fault("BusFault"); }
void UsageFault_Handler(void) { fault("UsageFault"); }

/* Before anything may touch a floating-point register: CP10 and CP11 full access. */
static void __attribute__((noinline)) enable_fpu(void) {
  volatile uint32_t* const cpacr = (volatile uint32_t*)0xE000ED88u;
  *cpacr |= 0xFu << 20;
  __asm volatile("dsb\n\tisb" ::: "memory");
}

/* Paints the main stack below the current frame so ddfsam_bm_stack_high_water() can measure it. */
static void __attribute__((noinline)) paint_stack(void) {
  uint32_t sp;
  __asm volatile("mov %0, sp" : "=r"(sp));
  for (uint32_t* p = &__stack_limit; (uint32_t)p < sp - 64u; ++p) *p = STACK_PAINT;
}

size_t ddfsam_bm_stack_size(void) { return (size_t)((uintptr_t)&_estack - (uintptr_t)&__stack_limit); }

size_t ddfsam_bm_stack_high_water(void) {
  const uint32_t* p = &__stack_limit;
  while (p < &_estack && *p == STACK_PAINT) ++p;
  return (size_t)((uintptr_t)&_estack - (uintptr_t)p);
}

enum { kMaxArgs = 16, kCmdlineBytes = 256 };
static char g_cmdline[kCmdlineBytes];
static char* g_argv[kMaxArgs + 1];

static int build_argv(void) {
  int argc = 0;
  const int n = ddfsam_bm_get_cmdline(g_cmdline, kCmdlineBytes);
  if (n > 0) {
    char* p = g_cmdline;
    while (*p != '\0' && argc < kMaxArgs) {
      while (*p == ' ') *p++ = '\0';
      if (*p == '\0') break;
      g_argv[argc++] = p;
      while (*p != '\0' && *p != ' ') ++p;
    }
  }
  if (argc == 0) g_argv[argc++] = (char*)"app";
  g_argv[argc] = 0;
  return argc;
}

void Reset_Handler(void) {
  enable_fpu();
  memcpy(&_sdata, &_sidata, (size_t)((uintptr_t)&_edata - (uintptr_t)&_sdata));
  memset(&_sbss, 0, (size_t)((uintptr_t)&_ebss - (uintptr_t)&_sbss));
  paint_stack();
  ddfsam_bm_clock_init();
  __libc_init_array();
  const int argc = build_argv();
  ddfsam_bm_exit(main(argc, g_argv));
}

/* --- what newlib and libstdc++ expect from the startup files */
void _init(void) {}
void _fini(void) {}
void* __dso_handle = 0;

void _exit(int code) { ddfsam_bm_exit(code); }

void abort(void) {
  ddfsam_bm_write0("abort\n");
  ddfsam_bm_exit(134);
}

void __assert_func(const char* file, int line, const char* func, const char* expr) {
  (void)line;
  (void)func;
  ddfsam_bm_write0("assert failed: ");
  ddfsam_bm_write0(expr);
  ddfsam_bm_write0(" in ");
  ddfsam_bm_write0(file);
  ddfsam_bm_write0("\n");
  ddfsam_bm_exit(1);
}
