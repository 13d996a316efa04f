// One libFuzzer binary per reader (EXPCAP_FUZZ_TARGET names the fuzz_readers.h entry), so that each
// keeps a corpus of its own. A one-line expcap::Error is the only failure allowed.
#include <cstddef>
#include <cstdint>

#include "fuzz_input.h"
#include "fuzz_readers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const expcap::fuzz::ReadFn read = expcap::fuzz::FindReaderTarget(EXPCAP_FUZZ_TARGET).read;
  expcap::fuzz::ExpectResultOrError([&] { read(data, size); });
  return 0;
}
