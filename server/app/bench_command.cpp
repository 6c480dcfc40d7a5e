// `fluocast bench render`: median frame time of the ray caster over N frames (issue #2).
#include <ostream>

#include "app/commands.hpp"

namespace fluocast::app {

int run_bench(Args /*args*/, std::ostream& /*out*/, std::ostream& err) {
  err << "fluocast bench: not available yet in this build (render module in progress)\n";
  return 1;
}

}  // namespace fluocast::app
