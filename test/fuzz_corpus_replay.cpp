// Replays one fuzz target's corpus (CDPR_FUZZ_CORPUS) through it: a crash or an escaping
// exception fails the test.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

TEST(FuzzCorpus, EveryCorpusInputIsHandled) {
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(CDPR_FUZZ_CORPUS)) {
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()), 0)
        << entry.path();
    ++files;
  }
  EXPECT_GE(files, 1) << "empty corpus for " CDPR_FUZZ_NAME;
}

}  // namespace
