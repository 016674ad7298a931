// libFuzzer target: the annotated-pair parser (matches.csv and K.txt).
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  mvfilter::fuzz::parse_input(data, size);
  return 0;
}
