// Small helpers shared by the library sources. Private.
#pragma once

#include <string>

namespace expcap::library::internal {

// Current UTC time as "YYYY-MM-DDTHH:MM:SSZ".
std::string NowUtcIso8601();
// "expcap <version>" of this build.
std::string ExpcapVersion();

}  // namespace expcap::library::internal
