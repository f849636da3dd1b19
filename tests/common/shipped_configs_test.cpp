// Every config shipped in deploy/configs parses and validates.
#include <gtest/gtest.h>

#include <filesystem>

#include "skyforge/common/config.h"

namespace skyforge {
namespace {

TEST(ShippedConfigs, AllLoad) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(SKYFORGE_CONFIG_DIR)) {
    if (entry.path().extension() != ".pbtxt") continue;
    SCOPED_TRACE(entry.path().string());
    EXPECT_NO_THROW(load_experiment(entry.path().string()));
    ++n;
  }
  EXPECT_GE(n, 4);
}

}  // namespace
}  // namespace skyforge
