// The lanes kernel with DOPRI5 (lanes_kernel.hpp), its own translation unit.
#include "lanes_kernel.hpp"

namespace hsuv {

void lanes_detail::run_dopri5(const KernelSettings& K, const NextRun& next, const BuildRun& build, const RunDone& done,
                              const RunFailed& failed, Interrupt* interrupt) {
  run_method<Dopri5>(K, next, build, done, failed, interrupt);
}

}  // namespace hsuv
