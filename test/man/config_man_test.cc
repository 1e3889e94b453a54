// compassd.toml(5) names every key of the config schema, in its table.
//
// The page is generated from the schema's source text (src/man/
// gen_config_man.py); this test holds it against the compiled schema
// (config_internal::Schema()), so a key the script failed to read, or a key
// another branch added, cannot be missing from the page.
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "config/config_schema.h"

namespace compassd {
namespace {

std::string ReadPage() {
  std::ifstream in(COMPASSD_CONFIG_MAN_PAGE);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The section of the page for table `table` (from its .SS line to the next).
std::string TableSection(const std::string& page, const std::string& table) {
  const std::string header = ".SS \"[" + table + "]\"\n";
  const size_t start = page.find(header);
  if (start == std::string::npos) return "";
  const size_t end = page.find("\n.SS ", start + header.size());
  return page.substr(start, end == std::string::npos ? std::string::npos : end - start);
}

// The key name as the page writes it (roff: '-' escaped; names have none).
std::string KeyLine(const std::string& leaf) { return ".BR \"" + leaf + "\" \" = "; }

TEST(ConfigManPage, NamesEveryKeyOfTheSchemaInItsTable) {
  const std::string page = ReadPage();
  ASSERT_FALSE(page.empty()) << "cannot read " << COMPASSD_CONFIG_MAN_PAGE;
  int keys = 0;
  for (const config_internal::KeySpec& spec : config_internal::Schema()) {
    const size_t dot = spec.key.rfind('.');
    ASSERT_NE(dot, std::string::npos) << spec.key;
    const std::string table = spec.key.substr(0, dot);
    const std::string leaf = spec.key.substr(dot + 1);
    const std::string section = TableSection(page, table);
    ASSERT_FALSE(section.empty()) << "compassd.toml(5) has no section [" << table << "] for "
                                  << spec.key;
    EXPECT_NE(section.find(KeyLine(leaf)), std::string::npos)
        << "compassd.toml(5) does not list " << spec.key << " in [" << table << "]";
    ++keys;
  }
  EXPECT_GT(keys, 50);
  std::printf("compassd.toml(5) lists all %d keys of the schema\n", keys);
}

TEST(ConfigManPage, ShowsEachDefaultAndType) {
  const std::string page = ReadPage();
  // Spot checks of the generated parts: a default, a range, an enum's names.
  EXPECT_NE(page.find(".BR \"rate_hz\" \" = 100.0\""), std::string::npos);
  EXPECT_NE(page.find("Type: number, (0, 1]."), std::string::npos);  // forgetting_factor
  EXPECT_NE(page.find("one of \"sim\", \"replay\", \"iio\", \"i2c\""), std::string::npos);
}

}  // namespace
}  // namespace compassd
