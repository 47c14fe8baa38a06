// Canary for cmake/check_no_heap.sh: what the library is allowed to do (placement new into a
// caller's buffer, libm, memcpy), so the check has to accept the archive built from this file.
#include <cmath>
#include <cstring>
#include <new>

struct DdfsamCanaryItem {
  double value;
};

DdfsamCanaryItem* ddfsam_canary_place(void* buffer, const double* from) {
  DdfsamCanaryItem* item = new (buffer) DdfsamCanaryItem();
  std::memcpy(&item->value, from, sizeof(double));
  item->value = std::sin(item->value);
  return item;
}
