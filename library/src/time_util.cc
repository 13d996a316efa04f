#include "time_util.h"

#include <ctime>

namespace expcap::library::internal {

std::string NowUtcIso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buf;
}

std::string ExpcapVersion() { return std::string("expcap ") + EXPCAP_LIBRARY_VERSION; }

}  // namespace expcap::library::internal
