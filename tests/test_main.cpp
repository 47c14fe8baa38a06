// The test runner's main. Written here, not taken from libCatch2WithMain, so the same tests can be
// cross-built for ARM and run under qemu.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

int main(int argc, char* argv[]) { return Catch::Session().run(argc, argv); }
