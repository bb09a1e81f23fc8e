// The model inversion u = numerator / g3 of the model-based laws, clipped to +-1000 delta_max:
// at g3 = 0 (exactly, or below 1e-300) it returns the limit the quotient tends to from the
// physical side g3 < 0 (the elevator's pitch effect is negative), i.e. the same value as for a
// tiny negative g3.
#include <gtest/gtest.h>

#include "hsuv/controllers.hpp"
#include "hsuv/presets.hpp"

using namespace hsuv;

TEST(Inversion, ZeroG3TakesTheLimitFromNegativeG3) {
  const Model model(presets::torpedo_533(), presets::torpedo_533_environment(), ModelOptions{});
  const FeedbackLinearization ctl(model);
  const double limit = 1000.0 * model.vehicle().delta_max;
  for (double num : {1.0, -1.0, 1e-3, -2.5}) {
    const double tiny_negative = ctl.invert(num, -1e-200);
    EXPECT_EQ(tiny_negative, num > 0 ? -limit : limit);
    EXPECT_EQ(ctl.invert(num, 0.0), tiny_negative) << num;
    EXPECT_EQ(ctl.invert(num, -0.0), tiny_negative) << num;
  }
  EXPECT_DOUBLE_EQ(ctl.invert(3.0, -2.0), -1.5);  // away from 0: the quotient
}
