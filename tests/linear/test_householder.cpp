// householderTriangularize: checked against invariants that hold for any correct QR (upper
// triangular in the eliminated columns, R^T R == A^T A because Q is orthogonal) and against
// Eigen's own Householder QR (R is unique up to the sign of each row).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "ddfsam/linear/householder.hpp"

namespace {

using ddfsam::Scalar;
using ddfsam::linear::householderTriangularize;
using MatrixXs = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

// Tolerances are written for double; a float build gets what float can deliver.
constexpr double kRelTol = sizeof(Scalar) == 8 ? 1e-12 : 2e-5;

// A row-major buffer with row stride max(lda, n); columns n..stride-1 hold a sentinel that the
// routine must leave alone. (`lda` is kept from the shapes tables as a requested padding.)
struct Buffer {
  int m, n, lda;
  std::vector<Scalar> data;
  Buffer(int m_in, int n_in, int lda_in)
      : m(m_in), n(n_in), lda(std::max(lda_in, n_in)), data(static_cast<std::size_t>(std::max(lda_in, n_in)) * m_in, Scalar(12345.25)) {}
  Scalar& at(int i, int j) { return data[static_cast<std::size_t>(i) * lda + j]; }
  Eigen::MatrixXd dense() {
    Eigen::MatrixXd a(m, n);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < n; ++j) a(i, j) = static_cast<double>(at(i, j));
    return a;
  }
};

int triangularize(Buffer& b, int k) {
  std::vector<Scalar> work(static_cast<std::size_t>(b.n) + 1);
  return householderTriangularize(b.data.data(), b.m, b.n, b.lda, k, nullptr, nullptr, work.data());
}

Buffer randomBuffer(std::mt19937& rng, int m, int n, int lda) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Buffer b(m, n, lda);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < m; ++i) b.at(i, j) = static_cast<Scalar>(normal(rng));
  return b;
}

double relativeGramError(const Eigen::MatrixXd& before, const Eigen::MatrixXd& after) {
  const Eigen::MatrixXd g0 = before.transpose() * before;
  const Eigen::MatrixXd g1 = after.transpose() * after;
  const double scale = std::max(g0.norm(), 1e-300);
  return (g1 - g0).norm() / scale;
}

// Runs the routine on `b` (triangularizing k columns) and checks every property that must hold.
void checkTriangularize(Buffer& b, int k) {
  const Eigen::MatrixXd before = b.dense();
  triangularize(b, k);
  const Eigen::MatrixXd after = b.dense();

  // Upper triangular in the eliminated columns: exactly zero below the diagonal.
  for (int j = 0; j < k; ++j)
    for (int i = j + 1; i < b.m; ++i) {
      INFO("entry (" << i << ", " << j << ") of a " << b.m << "x" << b.n << " matrix, k = " << k);
      CHECK(after(i, j) == 0.0);
    }
  // Q is orthogonal: the Gram matrix of all n columns is unchanged.
  INFO("m = " << b.m << ", n = " << b.n << ", k = " << k);
  CHECK(relativeGramError(before, after) <= kRelTol);
  CHECK(after.allFinite());
  // The padding columns beyond n are never touched.
  for (int i = 0; i < b.m; ++i)
    for (int j = b.n; j < b.lda; ++j) CHECK(b.at(i, j) == Scalar(12345.25));
}

}  // namespace

TEST_CASE("householderTriangularize: full triangularization of random tall and square matrices", "[linear][householder]") {
  std::mt19937 rng(20240601);
  const int shapes[][3] = {{1, 1, 1}, {5, 1, 5}, {4, 4, 4}, {7, 3, 9}, {12, 5, 12}, {20, 8, 23}, {9, 9, 11}, {40, 13, 40}};
  for (const auto& s : shapes) {
    Buffer b = randomBuffer(rng, s[0], s[1], s[2]);
    checkTriangularize(b, std::min(s[0], s[1]));
  }
}

TEST_CASE("householderTriangularize: R matches Eigen's HouseholderQR up to row signs", "[linear][householder]") {
  std::mt19937 rng(7);
  const int shapes[][2] = {{6, 3}, {10, 10}, {15, 7}, {8, 12}};
  for (const auto& s : shapes) {
    const int m = s[0], n = s[1], k = std::min(m, n);
    Buffer b = randomBuffer(rng, m, n, m);
    const Eigen::MatrixXd a = b.dense();
    triangularize(b, k);
    const Eigen::MatrixXd r = b.dense();
    const Eigen::MatrixXd ref = Eigen::HouseholderQR<Eigen::MatrixXd>(a).matrixQR().topRows(k).triangularView<Eigen::Upper>();
    for (int i = 0; i < k; ++i) {
      // Rows of R are unique up to sign when A has full column rank (random A does).
      const double sign = (r(i, i) >= 0) == (ref(i, i) >= 0) ? 1.0 : -1.0;
      const double err = (r.row(i) - sign * ref.row(i)).norm() / ref.row(i).norm();
      INFO("m = " << m << ", n = " << n << ", row " << i);
      CHECK(err <= 1e3 * kRelTol);
    }
  }
}

TEST_CASE("householderTriangularize: partial k below min(m n) transforms the remaining columns orthogonally", "[linear][householder]") {
  std::mt19937 rng(99);
  const int cases[][4] = {{10, 6, 10, 2}, {10, 6, 12, 5}, {8, 8, 8, 3}, {30, 12, 31, 1}, {5, 9, 5, 2}, {6, 4, 6, 0}};
  for (const auto& c : cases) {
    Buffer b = randomBuffer(rng, c[0], c[1], c[2]);
    checkTriangularize(b, c[3]);
  }
  SECTION("k = 0 changes nothing") {
    Buffer b = randomBuffer(rng, 6, 4, 7);
    const std::vector<Scalar> copy = b.data;
    triangularize(b, 0);
    CHECK(b.data == copy);
  }
}

TEST_CASE("householderTriangularize: wide matrices (m < n)", "[linear][householder]") {
  std::mt19937 rng(5);
  const int shapes[][3] = {{1, 4, 1}, {2, 7, 3}, {3, 10, 3}, {6, 15, 8}};
  for (const auto& s : shapes) {
    Buffer b = randomBuffer(rng, s[0], s[1], s[2]);
    checkTriangularize(b, s[0]);
  }
}

TEST_CASE("householderTriangularize: zero columns and already-zero subcolumns", "[linear][householder]") {
  std::mt19937 rng(11);
  SECTION("an all-zero column in the eliminated range") {
    Buffer b = randomBuffer(rng, 8, 5, 8);
    for (int i = 0; i < 8; ++i) b.at(i, 1) = 0;
    checkTriangularize(b, 5);
  }
  SECTION("every column zero") {
    Buffer b(6, 4, 6);
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 6; ++i) b.at(i, j) = 0;
    triangularize(b, 4);
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 6; ++i) CHECK(b.at(i, j) == 0);
  }
  SECTION("a column that is already zero below the diagonal is left alone") {
    Buffer b = randomBuffer(rng, 7, 4, 7);
    for (int i = 1; i < 7; ++i) b.at(i, 0) = 0;
    checkTriangularize(b, 4);
  }
  SECTION("a column that becomes zero below the diagonal after the earlier reflections") {
    // Column 2 = column 0 + column 1: after two reflections nothing is left below row 1.
    Buffer b = randomBuffer(rng, 9, 5, 9);
    for (int i = 0; i < 9; ++i) b.at(i, 2) = b.at(i, 0) + b.at(i, 1);
    checkTriangularize(b, 5);
  }
  SECTION("a zero last row-block: rank-deficient tall matrix") {
    Buffer b = randomBuffer(rng, 10, 3, 10);
    for (int j = 0; j < 3; ++j)
      for (int i = 5; i < 10; ++i) b.at(i, j) = 0;
    checkTriangularize(b, 3);
  }
}

TEST_CASE("householderTriangularize: extreme scales neither overflow nor underflow", "[linear][householder]") {
  // The squares of 1e-170 underflow and those of 1e170 overflow in double; the routine scales.
  if (sizeof(Scalar) != 8) return;
  std::mt19937 rng(3);
  for (const double scale : {1e-170, 1e170}) {
    Buffer b = randomBuffer(rng, 9, 4, 9);
    const Eigen::MatrixXd a = b.dense();
    for (Scalar& v : b.data) v = static_cast<Scalar>(v * scale);
    triangularize(b, 4);
    const Eigen::MatrixXd r = b.dense() / scale;
    REQUIRE(r.allFinite());
    const Eigen::MatrixXd ref = Eigen::HouseholderQR<Eigen::MatrixXd>(a).matrixQR().topRows(4).triangularView<Eigen::Upper>();
    for (int i = 0; i < 4; ++i) {
      INFO("scale " << scale << ", row " << i);
      CHECK(std::abs(std::abs(r(i, i)) - std::abs(ref(i, i))) <= 1e-12 * std::abs(ref(i, i)));
      const double sign = (r(i, i) >= 0) == (ref(i, i) >= 0) ? 1.0 : -1.0;
      CHECK((r.row(i) - sign * ref.row(i)).norm() <= 1e-11 * ref.row(i).norm());
    }
    for (int i = 4; i < 9; ++i) CHECK(r.row(i).norm() == 0.0);
  }
}

TEST_CASE("householderTriangularize: staircase equals the plain triangularization", "[linear][householder]") {
  // Rows sorted by leading column with exact zeros before each lead: the staircase variant must
  // give the same Gram matrix as the plain one, and be upper triangular.
  std::mt19937 rng(77);
  std::uniform_int_distribution<int> lead_of(0, 6);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const int m = 12, n = 8;
    std::vector<int> leads(m);
    for (int& l : leads) l = lead_of(rng);
    std::sort(leads.begin(), leads.end());
    Buffer b(m, n, n);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < n; ++j) b.at(i, j) = j < leads[i] ? Scalar(0) : static_cast<Scalar>(normal(rng));
    std::vector<int> row_end(n, 0);
    for (int j = 0; j < n; ++j)
      for (int l : leads) row_end[j] += l <= j ? 1 : 0;
    const Eigen::MatrixXd before = b.dense();
    std::vector<Scalar> work(n);
    std::vector<int> pivots(n);
    const int p = householderTriangularize(b.data.data(), m, n, n, n, row_end.data(), pivots.data(), work.data());
    const Eigen::MatrixXd after = b.dense();
    CHECK(relativeGramError(before, after) <= kRelTol);
    Eigen::FullPivLU<Eigen::MatrixXd> lu(before);
    CHECK(p == lu.rank());
    for (int j = 0; j < n; ++j)
      if (pivots[j] >= 0)
        for (int i = pivots[j] + 1; i < m; ++i) CHECK(after(i, j) == 0.0);
    for (int i = p; i < m; ++i) CHECK(after.row(i).norm() == 0.0);
  }
}

TEST_CASE("householderTriangularize: a column without a pivot does not advance the pivot row", "[linear][householder]") {
  std::mt19937 rng(8);
  Buffer b = randomBuffer(rng, 6, 4, 4);
  for (int i = 0; i < 6; ++i) b.at(i, 1) = 0;
  const Eigen::MatrixXd before = b.dense();
  std::vector<Scalar> work(4);
  std::vector<int> pivots(4);
  const int p = householderTriangularize(b.data.data(), 6, 4, 4, 4, nullptr, pivots.data(), work.data());
  CHECK(p == 3);
  CHECK(pivots == std::vector<int>{0, -1, 1, 2});
  CHECK(relativeGramError(before, b.dense()) <= kRelTol);
}

TEST_CASE("householderTriangularize: the run-time kernel is bitwise the portable one, at every width", "[linear][householder]") {
  // On x86-64 with AVX the dispatched kernel is a 32-byte-vector build; elsewhere both calls run
  // the same code. Every width from 1 to 70 covers each chunk size and every column tail (up to
  // seven columns: eight float lanes), with and without a staircase.
  INFO("kernel: " << ddfsam::linear::householderKernelName());
  std::mt19937 rng(2024);
  std::uniform_int_distribution<int> extra_rows(0, 12);
  for (int n = 1; n <= 70; ++n) {
    for (int staircase = 0; staircase < 2; ++staircase) {
      const int m = n / 2 + 1 + extra_rows(rng);
      Buffer a = randomBuffer(rng, m, n, n + 1);
      std::vector<int> row_end(n, m);
      if (staircase) {
        // Row i leads at column i / 2 (zeros before it), so the staircase has steps of two rows.
        for (int i = 0; i < m; ++i)
          for (int j = 0; j < std::min(i / 2, n); ++j) a.at(i, j) = 0;
        for (int j = 0; j < n; ++j) row_end[j] = std::min(m, 2 * j + 2);
      }
      Buffer b = a;
      std::vector<Scalar> work(static_cast<std::size_t>(n));
      std::vector<int> pivots_a(n), pivots_b(n);
      const int* ends = staircase ? row_end.data() : nullptr;
      const int pa = householderTriangularize(a.data.data(), m, n, a.lda, n, ends, pivots_a.data(), work.data());
      const int pb = ddfsam::linear::householderTriangularizePortable(b.data.data(), m, n, b.lda, n, ends,
                                                                      pivots_b.data(), work.data());
      INFO("m = " << m << ", n = " << n << ", staircase " << staircase);
      CHECK(pa == pb);
      CHECK(pivots_a == pivots_b);
      CHECK(a.data == b.data);
    }
  }
  for (int n = 1; n <= 40; ++n) {
    Buffer b = randomBuffer(rng, n + 3, n, n);
    checkTriangularize(b, std::min(n, n + 3));
  }
}
