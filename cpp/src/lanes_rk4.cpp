// The lanes kernel with RK4 (lanes_kernel.hpp), its own translation unit.
#include "lanes_kernel.hpp"

namespace hsuv {

void lanes_detail::run_rk4(const KernelSettings& K, const NextRun& next, const BuildRun& build, const RunDone& done,
                           const RunFailed& failed, Interrupt* interrupt) {
  run_method<Rk4>(K, next, build, done, failed, interrupt);
}

}  // namespace hsuv
