// libFuzzer target: select() on arbitrary floats.
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  mvfilter::fuzz::select_input(data, size);
  return 0;
}
