#include "labbra/util/version.h"

namespace labbra {

std::string_view labbraVersion() { return LABBRA_VERSION; }

}  // namespace labbra
