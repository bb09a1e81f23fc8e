// Sea states of the sea tests (tests/cpp/test_sea.cpp, test_strip_sea.cpp).
#pragma once

#include <limits>

#include "hsuv/sea.hpp"

namespace hsuv::testing {

/// A regular Airy wave of height H [m] and period T [s].
inline SeaState regular(double H, double T, double phase = 0.3, double depth = std::numeric_limits<double>::infinity(),
                        double direction = 1.0) {
  SeaState s;
  s.kind = SeaState::Kind::Regular;
  s.height = H;
  s.period = T;
  s.phase = phase;
  s.depth = depth;
  s.direction = direction;
  return s;
}

/// A JONSWAP sea of significant height hs [m], peak period tp [s] and n components.
inline SeaState jonswap(double hs, double tp, int n, int seed = 7) {
  SeaState s;
  s.kind = SeaState::Kind::Jonswap;
  s.height = hs;
  s.period = tp;
  s.components = n;
  s.seed = seed;
  return s;
}

}  // namespace hsuv::testing
