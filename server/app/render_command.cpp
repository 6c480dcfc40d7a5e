// `fluocast render`: headless batch rendering of one view to a PNG (issue #2).
#include <ostream>

#include "app/commands.hpp"

namespace fluocast::app {

int run_render(Args /*args*/, std::ostream& /*out*/, std::ostream& err) {
  err << "fluocast render: not available yet in this build (render module in progress)\n";
  return 1;
}

}  // namespace fluocast::app
