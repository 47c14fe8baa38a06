/* The POSIX port (Linux boards and the PC): CLOCK_MONOTONIC clock, a UDP "radio" (one
 * non-blocking socket, broadcast or multicast), stderr log, an assert that logs and aborts.
 * Plain C; fills a ddfsam_port (port.h).
 *
 * The UDP link: every node binds the same port with SO_REUSEADDR + SO_REUSEPORT (so several
 * processes on one machine can share it) and sends each datagram to one address:
 *   - a broadcast address (default 127.255.255.255: the loopback broadcast, every process on this
 *     machine; on a robot's LAN use its subnet broadcast, e.g. 192.168.1.255): SO_BROADCAST;
 *   - a multicast group (224.0.0.0/4, e.g. 239.255.77.1): joined on `interface_address`
 *     (127.0.0.1 to stay on this machine), with IP_MULTICAST_LOOP on so processes on the same host
 *     hear each other.
 * A plain unicast address such as 127.0.0.1 does NOT make a team: with SO_REUSEPORT the kernel
 * hands each unicast datagram to one of the sockets only (load balancing), not to all of them.
 * A node hears its own datagrams back; the protocol ignores messages carrying its own id.
 */
#ifndef DDFSAM_PORT_POSIX_PORT_H
#define DDFSAM_PORT_POSIX_PORT_H

#include <stdint.h>

#include "ddfsam/port/port.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ddfsam_posix {
  int fd;                    /* -1 when no radio */
  uint32_t dest_address;     /* network byte order */
  uint16_t dest_port;        /* network byte order */
  const char* tag;           /* prefix of log lines, e.g. "node 1" (not copied) */
  int log_level;             /* lines above this level are dropped (default DDFSAM_LOG_INFO) */
  uint64_t send_errors;
  uint64_t send_busy;
  uint64_t receive_errors;
} ddfsam_posix;

/* Clears `posix` (no radio) and fills `port` with its hooks; port->context = posix. */
void ddfsam_posix_init(ddfsam_posix* posix, ddfsam_port* port, const char* tag);

/* Opens the UDP link: `address` is a dotted IPv4 broadcast, multicast or unicast address,
 * `interface_address` the interface of a multicast group (NULL or "" = any). Returns 0, or -1
 * with errno set and a line on stderr naming the failing call. */
int ddfsam_posix_udp_open(ddfsam_posix* posix, const char* address, uint16_t port, const char* interface_address);
void ddfsam_posix_udp_close(ddfsam_posix* posix);

/* The hooks themselves (context: a ddfsam_posix*). */
uint64_t ddfsam_posix_now_us(void* context);
int ddfsam_posix_send(void* context, const uint8_t* bytes, size_t size);
int ddfsam_posix_receive(void* context, uint8_t* buffer, size_t capacity, size_t* size);
void ddfsam_posix_log(void* context, int level, const char* message);
void ddfsam_posix_assert_failed(void* context, const char* expression, const char* file, int line);

#ifdef __cplusplus
}
#endif

#endif /* DDFSAM_PORT_POSIX_PORT_H */
