#define _GNU_SOURCE 1
#include "posix_port.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

void ddfsam_posix_init(ddfsam_posix* posix, ddfsam_port* port, const char* tag) {
  memset(posix, 0, sizeof *posix);
  posix->fd = -1;
  posix->tag = tag != NULL ? tag : "ddfsam";
  posix->log_level = DDFSAM_LOG_INFO;
  memset(port, 0, sizeof *port);
  port->context = posix;
  port->now_us = ddfsam_posix_now_us;
  port->send = ddfsam_posix_send;
  port->receive = ddfsam_posix_receive;
  port->log = ddfsam_posix_log;
  port->assert_failed = ddfsam_posix_assert_failed;
}

static int fail(ddfsam_posix* posix, const char* what) {
  const int saved = errno;
  fprintf(stderr, "%s: udp: %s: %s\n", posix->tag, what, strerror(saved));
  if (posix->fd >= 0) close(posix->fd);
  posix->fd = -1;
  errno = saved;
  return -1;
}

int ddfsam_posix_udp_open(ddfsam_posix* posix, const char* address, uint16_t port, const char* interface_address) {
  struct in_addr dest;
  if (address == NULL || inet_pton(AF_INET, address, &dest) != 1) {
    errno = EINVAL;
    return fail(posix, "bad IPv4 address");
  }
  struct in_addr iface;
  iface.s_addr = htonl(INADDR_ANY);
  if (interface_address != NULL && interface_address[0] != '\0' && inet_pton(AF_INET, interface_address, &iface) != 1) {
    errno = EINVAL;
    return fail(posix, "bad interface address");
  }
  posix->fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (posix->fd < 0) return fail(posix, "socket");
  const int one = 1;
  if (setsockopt(posix->fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0) return fail(posix, "SO_REUSEADDR");
#ifdef SO_REUSEPORT
  if (setsockopt(posix->fd, SOL_SOCKET, SO_REUSEPORT, &one, sizeof one) != 0) return fail(posix, "SO_REUSEPORT");
#endif
  if (setsockopt(posix->fd, SOL_SOCKET, SO_BROADCAST, &one, sizeof one) != 0) return fail(posix, "SO_BROADCAST");
  struct sockaddr_in local;
  memset(&local, 0, sizeof local);
  local.sin_family = AF_INET;
  local.sin_port = htons(port);
  local.sin_addr.s_addr = htonl(INADDR_ANY);
  if (bind(posix->fd, (const struct sockaddr*)&local, sizeof local) != 0) return fail(posix, "bind");
  const uint32_t host_order = ntohl(dest.s_addr);
  if ((host_order >> 28) == 0xE) { /* 224.0.0.0/4: multicast */
    struct ip_mreq group;
    group.imr_multiaddr = dest;
    group.imr_interface = iface;
    if (setsockopt(posix->fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &group, sizeof group) != 0)
      return fail(posix, "IP_ADD_MEMBERSHIP");
    if (iface.s_addr != htonl(INADDR_ANY) &&
        setsockopt(posix->fd, IPPROTO_IP, IP_MULTICAST_IF, &iface, sizeof iface) != 0)
      return fail(posix, "IP_MULTICAST_IF");
    const unsigned char loop = 1;
    if (setsockopt(posix->fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop) != 0)
      return fail(posix, "IP_MULTICAST_LOOP");
  }
  posix->dest_address = dest.s_addr;
  posix->dest_port = htons(port);
  return 0;
}

void ddfsam_posix_udp_close(ddfsam_posix* posix) {
  if (posix->fd >= 0) close(posix->fd);
  posix->fd = -1;
}

uint64_t ddfsam_posix_now_us(void* context) {
  (void)context;
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

int ddfsam_posix_send(void* context, const uint8_t* bytes, size_t size) {
  ddfsam_posix* posix = (ddfsam_posix*)context;
  if (posix->fd < 0) return DDFSAM_PORT_ERROR;
  struct sockaddr_in to;
  memset(&to, 0, sizeof to);
  to.sin_family = AF_INET;
  to.sin_port = posix->dest_port;
  to.sin_addr.s_addr = posix->dest_address;
  for (;;) {
    const ssize_t n = sendto(posix->fd, bytes, size, MSG_DONTWAIT, (const struct sockaddr*)&to, sizeof to);
    if (n == (ssize_t)size) return DDFSAM_PORT_OK;
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
      ++posix->send_busy;
      return DDFSAM_PORT_AGAIN;
    }
    ++posix->send_errors;
    return DDFSAM_PORT_ERROR;
  }
}

int ddfsam_posix_receive(void* context, uint8_t* buffer, size_t capacity, size_t* size) {
  ddfsam_posix* posix = (ddfsam_posix*)context;
  *size = 0;
  if (posix->fd < 0) return DDFSAM_PORT_AGAIN;
  for (;;) {
    /* MSG_TRUNC: the datagram's real length comes back even when it did not fit. */
    const ssize_t n = recv(posix->fd, buffer, capacity, MSG_DONTWAIT | MSG_TRUNC);
    if (n >= 0) {
      if ((size_t)n > capacity) return DDFSAM_PORT_TRUNCATED;
      if (n == 0) continue; /* an empty datagram carries nothing */
      *size = (size_t)n;
      return DDFSAM_PORT_OK;
    }
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return DDFSAM_PORT_AGAIN;
    /* An ICMP error queued on the socket by an earlier send: not a datagram, not fatal. */
    if (errno == ECONNREFUSED || errno == EHOSTUNREACH || errno == ENETUNREACH) continue;
    ++posix->receive_errors;
    return DDFSAM_PORT_ERROR;
  }
}

void ddfsam_posix_log(void* context, int level, const char* message) {
  const ddfsam_posix* posix = (const ddfsam_posix*)context;
  if (level > posix->log_level) return;
  static const char* const names[] = {"error", "warn", "info", "debug"};
  const char* name = level >= 0 && level <= 3 ? names[level] : "log";
  fprintf(stderr, "%s: %s: %s\n", posix->tag, name, message);
}

void ddfsam_posix_assert_failed(void* context, const char* expression, const char* file, int line) {
  const ddfsam_posix* posix = (const ddfsam_posix*)context;
  fprintf(stderr, "%s: assertion failed: %s (%s:%d)\n", posix->tag, expression, file, line);
  fflush(stderr);
  abort();
}
