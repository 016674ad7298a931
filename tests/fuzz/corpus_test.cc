// Replays the fuzz corpora (tests/fuzz/corpus/*) through the fuzz targets' code in a normal
// build, so that every input libFuzzer ever found stays a regression test.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "fuzz_inputs.h"

namespace {
namespace fs = std::filesystem;

std::vector<std::uint8_t> read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

int replay(const char* folder, void (*target)(const std::uint8_t*, std::size_t)) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(fs::path(MVFILTER_FUZZ_CORPUS) / folder)) {
    const std::vector<std::uint8_t> data = read(e.path());
    target(data.data(), data.size());
    ++n;
  }
  return n;
}

TEST(FuzzCorpus, ParserInputsReplayCleanly) {
  EXPECT_GT(replay("parse", mvfilter::fuzz::parse_input), 0);
}

TEST(FuzzCorpus, SelectInputsReplayCleanly) {
  EXPECT_GT(replay("select", mvfilter::fuzz::select_input), 0);
}

}  // namespace
