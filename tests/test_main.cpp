// The test runner's main. Written here, not taken from libCatch2WithMain, so the same tests can be
// cross-built for ARM and run under qemu.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

int main(int argc, char* argv[]) {
  // Catch prints floats with 5 digits by default, which shows a float build's near misses as
  // "0.0f < 1e-09"; 9 digits print every float exactly (doubles keep Catch's default).
  Catch::StringMaker<float>::precision = 9;
  return Catch::Session().run(argc, argv);
}
