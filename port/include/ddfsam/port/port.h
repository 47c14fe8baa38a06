/* ddfsam_port: the hooks a robot fills in so that ddfsam::port::RobotLoop can run a Robot on it.
 * One plain C struct of function pointers plus a context pointer, usable from C and C++; the
 * library itself (lib/) never sees it: only port/ does.
 *
 * Common contract of every hook:
 *   - `context` is the struct's own `context` field, passed back unchanged.
 *   - Hooks are called from the one thread (or main loop) that runs the RobotLoop, never
 *     concurrently with each other for the same port, and never from an interrupt by the library.
 *     They need not be reentrant. A hook must not call back into the RobotLoop or the Robot.
 *   - No hook may block for long: the loop is a cooperative main loop. send and receive are
 *     non-blocking by contract; log may block for as long as the output takes (stderr,
 *     semihosting) and should be left null on a robot where that is too slow.
 *   - A null hook means "not available": now_us is required; send/receive null means no radio
 *     (the loop then neither sends nor receives); log null drops messages; assert_failed null
 *     keeps the library's default handler (abort).
 */
#ifndef DDFSAM_PORT_PORT_H
#define DDFSAM_PORT_PORT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes of send and receive. */
enum ddfsam_port_result {
  DDFSAM_PORT_OK = 0,        /* done: one datagram sent / one datagram received */
  DDFSAM_PORT_AGAIN = 1,     /* not now: transmitter busy (send) / nothing pending (receive) */
  DDFSAM_PORT_TRUNCATED = 2, /* receive only: a datagram larger than the buffer arrived and was
                                discarded; *size is 0. Call again for the next one. */
  DDFSAM_PORT_ERROR = -1     /* the link failed (socket error, radio fault); the loop counts it
                                and stops using the hook for the rest of the step */
};

/* Log levels, most severe first. */
enum ddfsam_port_log_level {
  DDFSAM_LOG_ERROR = 0,
  DDFSAM_LOG_WARN = 1,
  DDFSAM_LOG_INFO = 2,
  DDFSAM_LOG_DEBUG = 3
};

typedef struct ddfsam_port {
  /* Passed back to every hook. */
  void* context;

  /* Monotonic time in microseconds: never decreases, arbitrary origin, must not wrap within a
   * mission (64 bits: a 32-bit cycle counter must be extended by the port). Required. Cheap;
   * callable any time. */
  uint64_t (*now_us)(void* context);

  /* Broadcasts one datagram of `size` bytes (1 .. the team's MTU) to every robot in range.
   * Non-blocking. DDFSAM_PORT_OK when the datagram was handed to the link (delivery is never
   * guaranteed: the protocol tolerates loss); DDFSAM_PORT_AGAIN when the link cannot take it
   * now (nothing was sent; the loop keeps the datagram and offers it again on its next step);
   * DDFSAM_PORT_ERROR on a failure (the datagram is dropped). `bytes` is only valid during the
   * call: copy it if it is queued. */
  int (*send)(void* context, const uint8_t* bytes, size_t size);

  /* Takes one received datagram, if any, into `buffer` (capacity bytes) and sets *size to its
   * length. Non-blocking: DDFSAM_PORT_AGAIN with *size = 0 when nothing is pending;
   * DDFSAM_PORT_TRUNCATED (and *size = 0) for a datagram that did not fit, which is discarded;
   * DDFSAM_PORT_ERROR on a failure. Datagrams this robot sent itself may come back (a loopback
   * broadcast does): the protocol recognizes and ignores them. */
  int (*receive)(void* context, uint8_t* buffer, size_t capacity, size_t* size);

  /* One log line (no trailing newline; `message` is only valid during the call). May be null. */
  void (*log)(void* context, int level, const char* message);

  /* A library invariant failed (DDF_ASSERT). Must not return: halt, reset or exit. Installed as
   * ddfsam's assert handler by ddfsam::port::routeAsserts() (C++, robot_loop.hpp). May be null. */
  void (*assert_failed)(void* context, const char* expression, const char* file, int line);
} ddfsam_port;

/* printf-free helper for C callers: logs `message` through port->log if both are non-null. */
static inline void ddfsam_port_log(const ddfsam_port* port, int level, const char* message) {
  if (port != NULL && port->log != NULL) port->log(port->context, level, message);
}

#ifdef __cplusplus
}  /* extern "C" */
#endif

#endif /* DDFSAM_PORT_PORT_H */
