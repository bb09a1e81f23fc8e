// The lanes kernel with DOP853 (lanes_kernel.hpp), its own translation unit.
#include "lanes_kernel.hpp"

namespace hsuv {

void lanes_detail::run_dop853(const KernelSettings& K, const NextRun& next, const BuildRun& build, const RunDone& done,
                              const RunFailed& failed, Interrupt* interrupt) {
  run_method<Dop853>(K, next, build, done, failed, interrupt);
}

}  // namespace hsuv
