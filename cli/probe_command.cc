#include "commands.h"
namespace expcap::cli {
void RegisterProbe(CLI::App&, const GlobalFlags&) {}
}  // namespace expcap::cli
