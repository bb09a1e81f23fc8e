// The math functions of the templated physics (scalar.hpp) against glibc: within 1 ulp for sin,
// cos and atan2 over the arguments the simulator meets and far beyond, and Batch lanes equal the
// double instance bit for bit (including the huge arguments that go to glibc).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>

#include "hsuv/scalar.hpp"

using namespace hsuv;

namespace {

/// Distance in units in the last place between two finite doubles of the same sign.
double ulps(double a, double b) {
  if (a == b) return 0.0;
  if (std::signbit(a) != std::signbit(b)) return std::abs(a - b) / std::numeric_limits<double>::denorm_min();
  std::int64_t ia, ib;
  std::memcpy(&ia, &a, sizeof a);
  std::memcpy(&ib, &b, sizeof b);
  return static_cast<double>(ia > ib ? ia - ib : ib - ia);
}

}  // namespace

TEST(ScalarMath, SinCosWithinOneUlpOfGlibc) {
  std::mt19937_64 gen(1);
  double worst_sin = 0.0, worst_cos = 0.0;
  for (double range : {1e-300, 1e-8, 0.5, 3.2, 100.0, 1e4, 1.6e6}) {
    std::uniform_real_distribution<double> u(-range, range);
    for (int i = 0; i < 200000; ++i) {
      const double x = u(gen);
      double s, c;
      math::sincos(x, s, c);
      // Near a zero of sin or cos the absolute error is what counts (the ulp of the result shrinks).
      if (std::abs(std::sin(x)) > 1e-3) worst_sin = std::max(worst_sin, ulps(s, std::sin(x)));
      if (std::abs(std::cos(x)) > 1e-3) worst_cos = std::max(worst_cos, ulps(c, std::cos(x)));
      // Everywhere: an error below 1 ulp of max(|result|, 1e-3).
      ASSERT_LE(std::abs(s - std::sin(x)), 2.3e-16 * std::max(std::abs(std::sin(x)), 1e-3)) << x;
      ASSERT_LE(std::abs(c - std::cos(x)), 2.3e-16 * std::max(std::abs(std::cos(x)), 1e-3)) << x;
    }
  }
  std::printf("sin: %.0f ulp, cos: %.0f ulp from glibc at most\n", worst_sin, worst_cos);
  EXPECT_LE(worst_sin, 1.0);
  EXPECT_LE(worst_cos, 1.0);
  // Exact at the special points; huge and non-finite arguments are glibc's.
  double s, c;
  math::sincos(0.0, s, c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
  math::sincos(-0.0, s, c);
  EXPECT_TRUE(std::signbit(s));
  for (double x : {1e7, -3e9, 1e300}) {
    math::sincos(x, s, c);
    EXPECT_EQ(s, std::sin(x));
    EXPECT_EQ(c, std::cos(x));
  }
  math::sincos(INFINITY, s, c);
  EXPECT_TRUE(std::isnan(s) && std::isnan(c));
  math::sincos(NAN, s, c);
  EXPECT_TRUE(std::isnan(s) && std::isnan(c));
}

TEST(ScalarMath, Atan2WithinOneUlpOfGlibcInEveryQuadrant) {
  std::mt19937_64 gen(2);
  double worst = 0.0;
  for (double scale : {1e-200, 1e-5, 1.0, 40.0, 1e100}) {
    std::uniform_real_distribution<double> u(-scale, scale);
    for (int i = 0; i < 200000; ++i) {
      const double y = u(gen), x = u(gen);
      const double a = math::atan2(y, x), b = std::atan2(y, x);
      worst = std::max(worst, ulps(a, b));
      ASSERT_LE(ulps(a, b), 1.0) << y << ", " << x;
    }
  }
  std::printf("atan2: %.0f ulp from glibc at most\n", worst);
  for (double y : {0.0, -0.0, 1.0, -1.0})
    for (double x : {0.0, -0.0, 1.0, -1.0}) {
      if (x == 0.0 && y != 0.0) continue;
      EXPECT_EQ(math::atan2(y, x), std::atan2(y, x)) << y << ", " << x;
      EXPECT_EQ(std::signbit(math::atan2(y, x)), std::signbit(std::atan2(y, x))) << y << ", " << x;
    }
  EXPECT_EQ(math::atan2(1.0, 0.0), std::atan2(1.0, 0.0));
  EXPECT_EQ(math::atan2(-1.0, 0.0), std::atan2(-1.0, 0.0));
}

TEST(ScalarMath, BatchLanesEqualTheDoubleInstance) {
  std::mt19937_64 gen(3);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  for (int i = 0; i < 100000; ++i) {
    Batch<4> x, y;
    for (int j = 0; j < 4; ++j) {
      x.set(j, i % 97 == 0 && j == 2 ? 1e8 * u(gen) : u(gen));  // a lane beyond the reduction range
      y.set(j, u(gen));
    }
    Batch<4> s, c;
    math::sincos(x, s, c);
    const Batch<4> a = math::atan2(y, x), r = math::sqrt(math::abs(x));
    for (int j = 0; j < 4; ++j) {
      double sd, cd;
      math::sincos(x[j], sd, cd);
      ASSERT_EQ(std::memcmp(&sd, &s.v[j], 8), 0);
      ASSERT_EQ(std::memcmp(&cd, &c.v[j], 8), 0);
      const double ad = math::atan2(y[j], x[j]), rd = math::sqrt(math::abs(x[j]));
      ASSERT_EQ(std::memcmp(&ad, &a.v[j], 8), 0);
      ASSERT_EQ(std::memcmp(&rd, &r.v[j], 8), 0);
    }
  }
}
