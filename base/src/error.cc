#include "expcap/base/error.h"

namespace expcap {

void Require(bool condition, const std::string& message) {
  if (!condition) throw Error(message);
}

}  // namespace expcap
