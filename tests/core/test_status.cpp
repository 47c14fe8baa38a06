// Status names, Result<T>, DDF_TRY / DDF_ASSIGN_OR_RETURN and the replaceable assert handler.
#include <catch2/catch.hpp>

#include <csignal>
#include <cstring>
#include <set>
#include <string>

#include "ddfsam/core/assert.hpp"
#include "ddfsam/core/result.hpp"
#include "ddfsam/core/status.hpp"
#include "test_support/assert_catcher.hpp"

#if defined(__linux__)
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>
#define DDFSAM_TEST_HAVE_FORK 1
#endif

using ddfsam::Result;
using ddfsam::Status;

namespace {

// Every enumerator, written out here independently of the library's switch.
constexpr Status kAllStatuses[] = {
    Status::kOk,           Status::kInvalidArgument, Status::kNonFinite,     Status::kNonPositiveSigma,
    Status::kCapacityExceeded, Status::kOutOfMemory, Status::kNotFound,      Status::kAlreadyExists,
    Status::kNotInitialized,   Status::kSingular,    Status::kDegenerate,    Status::kNotConverged,
    Status::kDiverged,
};

}  // namespace

TEST_CASE("statusName gives every status a distinct, known, snake_case name", "[core][status]") {
  // The list above must be complete: enumerators are consecutive from 0 and kDiverged is last.
  constexpr std::size_t kCount = sizeof(kAllStatuses) / sizeof(kAllStatuses[0]);
  for (std::size_t i = 0; i < kCount; ++i) REQUIRE(static_cast<std::size_t>(kAllStatuses[i]) == i);

  std::set<std::string> names;
  for (const Status s : kAllStatuses) {
    const char* name = ddfsam::statusName(s);
    REQUIRE(name != nullptr);
    const std::string n(name);
    INFO("status " << static_cast<int>(s) << " -> '" << n << "'");
    CHECK(!n.empty());
    CHECK(n.find("unknown") == std::string::npos);
    for (const char c : n) CHECK(((c >= 'a' && c <= 'z') || c == '_'));
    names.insert(n);
  }
  CHECK(names.size() == kCount);
  CHECK(std::string(ddfsam::statusName(Status::kOk)) == "ok");
  CHECK(std::string(ddfsam::statusName(Status::kCapacityExceeded)) == "capacity_exceeded");

  // A value outside the enum still yields a string (and not one of the real names).
  const char* other = ddfsam::statusName(static_cast<Status>(200));
  REQUIRE(other != nullptr);
  CHECK(names.count(other) == 0);
}

namespace {

int g_try_reached = 0;

Status tryTwice(Status first, Status second) {
  g_try_reached = 0;
  DDF_TRY(first);
  g_try_reached = 1;
  DDF_TRY(second);
  g_try_reached = 2;
  return Status::kOk;
}

Result<int> half(int v) {
  if (v % 2 != 0) return Status::kInvalidArgument;
  return v / 2;
}

Status quarter(int v, int* out) {
  int h = -1;
  DDF_ASSIGN_OR_RETURN(h, half(v));
  DDF_ASSIGN_OR_RETURN(h, half(h));
  *out = h;
  return Status::kOk;
}

// Counts live instances, to check Result constructs and destroys its value exactly once.
struct Tracked {
  static int alive;
  static int constructed;
  int value;
  explicit Tracked(int v) : value(v) { ++alive; ++constructed; }
  Tracked(const Tracked& o) : value(o.value) { ++alive; ++constructed; }
  Tracked& operator=(const Tracked&) = delete;
  ~Tracked() {
    --alive;
    *static_cast<volatile int*>(&value) = -999;  // a destroyed value reads back as garbage
  }
};
int Tracked::alive = 0;
int Tracked::constructed = 0;

}  // namespace

TEST_CASE("DDF_TRY returns the first error and passes ok through", "[core][status]") {
  CHECK(tryTwice(Status::kOk, Status::kOk) == Status::kOk);
  CHECK(g_try_reached == 2);
  CHECK(tryTwice(Status::kNotFound, Status::kSingular) == Status::kNotFound);
  CHECK(g_try_reached == 0);
  CHECK(tryTwice(Status::kOk, Status::kSingular) == Status::kSingular);
  CHECK(g_try_reached == 1);
}

TEST_CASE("Result holds a value or a status", "[core][result]") {
  const Result<int> good = 42;
  REQUIRE(good.ok());
  CHECK(good.status() == Status::kOk);
  CHECK(good.value() == 42);
  CHECK(good.valueOr(7) == 42);

  const Result<int> bad = Status::kNotFound;
  CHECK_FALSE(bad.ok());
  CHECK(bad.status() == Status::kNotFound);
  CHECK(bad.valueOr(7) == 7);

  Result<int> mutable_result = 1;
  mutable_result.value() = 5;
  CHECK(mutable_result.value() == 5);

  struct Big {
    double a;
    char b;
    double c[3];
  };
  const Result<Big> big = Big{1.5, 'x', {2.0, 3.0, 4.0}};
  REQUIRE(big.ok());
  CHECK(big.value().a == 1.5);
  CHECK(big.value().b == 'x');
  CHECK(big.value().c[2] == 4.0);
  CHECK(reinterpret_cast<std::uintptr_t>(&big.value()) % alignof(Big) == 0);
}

TEST_CASE("Result copies and assigns values and statuses", "[core][result]") {
  Tracked::alive = 0;
  Tracked::constructed = 0;
  {
    const Result<Tracked> a = Tracked(3);
    CHECK(Tracked::alive == 1);
    Result<Tracked> b = a;  // copy of a value
    CHECK(Tracked::alive == 2);
    REQUIRE(b.ok());
    CHECK(b.value().value == 3);

    Result<Tracked> c = Status::kSingular;
    CHECK(Tracked::alive == 2);
    Result<Tracked> d = c;  // copy of a status
    CHECK(d.status() == Status::kSingular);
    CHECK(Tracked::alive == 2);

    c = a;  // status <- value
    REQUIRE(c.ok());
    CHECK(c.value().value == 3);
    CHECK(Tracked::alive == 3);

    b = d;  // value <- status: the old value is destroyed
    CHECK(b.status() == Status::kSingular);
    CHECK(Tracked::alive == 2);

    const Result<Tracked> e = Tracked(9);
    c = e;  // value <- value
    CHECK(c.value().value == 9);
    CHECK(Tracked::alive == 3);

    c = c;  // self-assignment keeps the value
    REQUIRE(c.ok());
    CHECK(c.value().value == 9);
    CHECK(Tracked::alive == 3);

    // The copy is independent of its source.
    Result<int> x = 1;
    Result<int> y = x;
    y.value() = 2;
    CHECK(x.value() == 1);
  }
  CHECK(Tracked::alive == 0);
  CHECK(Tracked::constructed >= 5);
}

TEST_CASE("DDF_ASSIGN_OR_RETURN assigns on success and returns the status on failure",
          "[core][result]") {
  int out = -1;
  CHECK(quarter(12, &out) == Status::kOk);
  CHECK(out == 3);
  out = -1;
  CHECK(quarter(6, &out) == Status::kInvalidArgument);  // 6 -> 3 -> odd
  CHECK(out == -1);
  CHECK(quarter(5, &out) == Status::kInvalidArgument);
  CHECK(out == -1);
}

namespace {

// Objects whose destructor must not be skipped by longjmp are kept in static storage.
void valueOfError() {
  static const Result<int> error = Status::kNotFound;
  (void)error.value();
}
void resultFromOk() {
  alignas(Result<int>) static unsigned char storage[sizeof(Result<int>)];
  new (storage) Result<int>(Status::kOk);  // a status-constructed Result must not be "ok"
}
int g_side_effects = 0;
void assertWithSideEffect() { DDF_ASSERT(++g_side_effects == 1); }
void assertTrue() { DDF_ASSERT(1 + 1 == 2); }
int g_false_line = 0;
void assertFalse() {
  g_false_line = __LINE__ + 1;
  DDF_ASSERT(false);
}

// Restores whatever handler was installed when the test started.
struct HandlerGuard {
  ddfsam::AssertHandler saved = ddfsam::setAssertHandler(nullptr);
  HandlerGuard() { ddfsam::setAssertHandler(saved); }
  ~HandlerGuard() { ddfsam::setAssertHandler(saved); }
};

int g_recorded = 0;
void recordingHandler(const char*, const char*, int) {
  ++g_recorded;
  std::longjmp(ddfsam::test::g_assert_jump, 1);
}

}  // namespace

TEST_CASE("DDF_ASSERT calls the installed handler with expression and location", "[core][assert]") {
  const HandlerGuard guard;
  using ddfsam::test::assertFires;
  using ddfsam::test::g_assert_record;

  REQUIRE(assertFires(assertFalse));
  CHECK(g_assert_record.count == 1);
  REQUIRE(g_assert_record.expression != nullptr);
  CHECK(std::string(g_assert_record.expression) == "false");
  REQUIRE(g_assert_record.file != nullptr);
  CHECK(std::string(g_assert_record.file).find("test_status.cpp") != std::string::npos);
  CHECK(g_assert_record.line == g_false_line);

  CHECK_FALSE(assertFires(assertTrue));
  CHECK(g_assert_record.count == 0);

  // The condition is evaluated exactly once.
  g_side_effects = 0;
  CHECK_FALSE(assertFires(assertWithSideEffect));
  CHECK(g_side_effects == 1);
  CHECK(assertFires(assertWithSideEffect));  // ++ gives 2 now: fails
  CHECK(g_side_effects == 2);

  // Library checks go through the same handler.
  CHECK(assertFires(valueOfError));
  CHECK(assertFires(resultFromOk));
}

TEST_CASE("setAssertHandler returns the previous handler and nullptr restores the default",
          "[core][assert]") {
  const HandlerGuard guard;
  const ddfsam::AssertHandler original = ddfsam::setAssertHandler(&recordingHandler);
  REQUIRE(original != nullptr);
  CHECK(original != &recordingHandler);

  // The installed handler is the one that runs.
  g_recorded = 0;
  if (setjmp(ddfsam::test::g_assert_jump) == 0) assertFalse();
  CHECK(g_recorded == 1);

  CHECK(ddfsam::setAssertHandler(nullptr) == &recordingHandler);
  const ddfsam::AssertHandler restored = ddfsam::setAssertHandler(&recordingHandler);
  CHECK(restored != nullptr);
  CHECK(restored != &recordingHandler);
  CHECK(ddfsam::setAssertHandler(restored) == &recordingHandler);
}

#if defined(DDFSAM_TEST_HAVE_FORK)
namespace {

void returningHandler(const char*, const char*, int) {}

// Runs `body` in a child process; true if the child died of SIGABRT.
template <typename Body>
bool childAborts(Body body) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::signal(SIGABRT, SIG_DFL);  // not Catch's fatal-signal reporter
    const int null_fd = open("/dev/null", O_WRONLY);
    if (null_fd >= 0) dup2(null_fd, 2);  // keep the child's abort chatter (qemu, ASan) quiet
    body();
    _exit(0);
  }
  int status = 0;
  if (pid < 0 || waitpid(pid, &status, 0) != pid) return false;
  return WIFSIGNALED(status) && WTERMSIG(status) == SIGABRT;
}

}  // namespace

TEST_CASE("The default handler aborts, and so does a handler that returns", "[core][assert]") {
  CHECK(childAborts([] {
    ddfsam::setAssertHandler(nullptr);
    assertFalse();
  }));
  CHECK(childAborts([] {
    ddfsam::setAssertHandler(&returningHandler);
    assertFalse();
  }));
  CHECK_FALSE(childAborts([] {
    ddfsam::setAssertHandler(nullptr);
    assertTrue();
  }));
}
#endif
