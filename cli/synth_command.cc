#include "commands.h"
namespace expcap::cli {
void RegisterSynth(CLI::App&, const GlobalFlags&) {}
}  // namespace expcap::cli
