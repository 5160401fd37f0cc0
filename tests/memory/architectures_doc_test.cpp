// proto/PROTOCOL.md §5.6 documents every architecture of memory's registry: its facts, the manifest's
// hyperparameter keys (type, default, unit, range, meaning) and the tensors of its weights archive (name and
// shape, with the default hyperparameters). This test parses that section and holds it to the registry, so
// the document cannot drift: an architecture added, a key or a tensor changed, fails here until the section
// says so (`vemx-memory architectures` prints it as the registry has it).

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "vemx/memory/novelty_model.hpp"

using namespace vemx::memory;

namespace {

struct DocArchitecture {
  std::string name;
  std::vector<std::pair<std::string, std::string>> facts;  ///< "- summary: ..." lines, in order
  std::vector<Hyperparameter> hyperparameters;
  std::vector<TensorShape> tensors;
};

std::string trim(std::string s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  return s.substr(first, s.find_last_not_of(" \t") - first + 1);
}

/// `name` without its backticks.
std::string unquote(const std::string& cell) {
  if (cell.size() >= 2 && cell.front() == '`' && cell.back() == '`') return cell.substr(1, cell.size() - 2);
  return cell;
}

/// The cells of a table row "| a | b |".
std::vector<std::string> cells(const std::string& row) {
  std::vector<std::string> out;
  std::stringstream in(row.substr(1));
  for (std::string cell; std::getline(in, cell, '|');) out.push_back(trim(cell));
  return out;
}

/// "[32, 4, 3, 3]" as numbers; fails the test on anything else.
std::vector<std::int64_t> shape_of(const std::string& text) {
  std::vector<std::int64_t> shape;
  EXPECT_TRUE(text.size() >= 2 && text.front() == '[' && text.back() == ']') << "a shape is written [a, b, ...]: " << text;
  std::stringstream in(text.substr(1, text.size() - 2));
  for (std::string part; std::getline(in, part, ',');) shape.push_back(std::stoll(trim(part)));
  return shape;
}

std::string protocol_md() {
  std::ifstream in(VEMX_PROTOCOL_MD);
  EXPECT_TRUE(in) << "cannot read " << VEMX_PROTOCOL_MD;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// The architectures of the section titled `heading`, up to the next heading of its level or above.
std::vector<DocArchitecture> parse_section(const std::string& markdown, const std::string& heading) {
  std::vector<DocArchitecture> out;
  std::stringstream in(markdown);
  bool inside = false;
  enum class Table { none, hyperparameters, tensors } table = Table::none;
  for (std::string line; std::getline(in, line);) {
    if (!inside) {
      inside = line == heading;
      continue;
    }
    if (line.rfind("## ", 0) == 0 || line.rfind("### ", 0) == 0) break;
    if (line.rfind("#### ", 0) == 0) {
      out.push_back({unquote(trim(line.substr(5))), {}, {}, {}});
      table = Table::none;
      continue;
    }
    if (out.empty()) continue;  // the section's introduction
    DocArchitecture& a = out.back();
    if (line.rfind("- ", 0) == 0 && table == Table::none) {
      const auto colon = line.find(": ");
      if (colon != std::string::npos) a.facts.emplace_back(line.substr(2, colon - 2), line.substr(colon + 2));
      continue;
    }
    if (line.rfind("|", 0) != 0) {
      if (trim(line).empty()) table = Table::none;
      continue;
    }
    const std::vector<std::string> row = cells(line);
    if (row.empty() || row[0].rfind("---", 0) == 0) continue;
    if (table == Table::none) {  // the header row
      table = row[0] == "hyperparameter" ? Table::hyperparameters : row[0] == "tensor" ? Table::tensors : Table::none;
      EXPECT_NE(table, Table::none) << a.name << ": a table that is neither hyperparameters nor tensors: " << line;
      continue;
    }
    if (table == Table::hyperparameters) {
      EXPECT_EQ(row.size(), 6u) << line;
      if (row.size() == 6) a.hyperparameters.push_back({unquote(row[0]), row[1], row[2], row[3], row[4], row[5]});
    } else {
      EXPECT_EQ(row.size(), 2u) << line;
      if (row.size() == 2) a.tensors.push_back({unquote(row[0]), shape_of(row[1])});
    }
  }
  EXPECT_TRUE(inside) << "no line '" << heading << "' in PROTOCOL.md";
  return out;
}

constexpr const char* kHeading = "### 5.6 Model architectures";

std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string out = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) out += (i ? ", " : "") + std::to_string(shape[i]);
  return out + "]";
}

}  // namespace

TEST(ProtocolDoc, ListsEveryArchitectureOfTheRegistryInItsOrder) {
  const std::vector<DocArchitecture> doc = parse_section(protocol_md(), kHeading);
  std::vector<std::string> names;
  for (const DocArchitecture& a : doc) names.push_back(a.name);
  EXPECT_EQ(names, novelty_models().architectures());
}

TEST(ProtocolDoc, EachArchitecturesFactsAreTheRegistrys) {
  for (const DocArchitecture& a : parse_section(protocol_md(), kHeading)) {
    const Architecture* known = novelty_models().find(a.name);
    ASSERT_NE(known, nullptr) << a.name << " is documented but not registered";
    const std::vector<std::pair<std::string, std::string>> expected = {{"summary", known->summary},
                                                                       {"learns during a trial", known->learns_online ? "yes" : "no"},
                                                                       {"rules", known->rules.empty() ? "none" : known->rules}};
    EXPECT_EQ(a.facts, expected) << a.name;
  }
}

TEST(ProtocolDoc, EveryHyperparameterKeyTypeDefaultUnitRangeAndMeaningIsTheRegistrys) {
  for (const DocArchitecture& a : parse_section(protocol_md(), kHeading)) {
    const Architecture* known = novelty_models().find(a.name);
    ASSERT_NE(known, nullptr) << a.name;
    ASSERT_EQ(a.hyperparameters.size(), known->hyperparameters.size()) << a.name << ": the number of keys";
    for (std::size_t i = 0; i < a.hyperparameters.size(); ++i) {
      const Hyperparameter &doc = a.hyperparameters[i], &reg = known->hyperparameters[i];
      EXPECT_EQ(doc.key, reg.key) << a.name << " row " << i;
      EXPECT_EQ(doc.type, reg.type) << a.name << "." << reg.key;
      EXPECT_EQ(doc.default_value, reg.default_value) << a.name << "." << reg.key;
      EXPECT_EQ(doc.unit, reg.unit) << a.name << "." << reg.key;
      EXPECT_EQ(doc.range, reg.range) << a.name << "." << reg.key;
      EXPECT_EQ(doc.doc, reg.doc) << a.name << "." << reg.key;
    }
  }
}

TEST(ProtocolDoc, EveryTensorNameAndShapeIsTheDefaultModels) {
  for (const DocArchitecture& a : parse_section(protocol_md(), kHeading)) {
    ASSERT_NE(novelty_models().find(a.name), nullptr) << a.name;
    const std::vector<TensorShape> model = novelty_models().default_tensors(a.name);
    ASSERT_EQ(a.tensors.size(), model.size()) << a.name << ": the number of tensors";
    for (std::size_t i = 0; i < model.size(); ++i) {
      EXPECT_EQ(a.tensors[i].name, model[i].name) << a.name << " row " << i;
      EXPECT_EQ(a.tensors[i].shape, model[i].shape) << a.name << " " << model[i].name << ": the document says " << shape_text(a.tensors[i].shape)
                                                    << ", the model has " << shape_text(model[i].shape);
    }
  }
}

TEST(ProtocolDoc, TheParserSeesAChangedShape) {
  // The test above can fail: a section with one shape changed no longer matches.
  std::string markdown = protocol_md();
  const std::vector<TensorShape> model = novelty_models().default_tensors("convlstm");
  const std::string row = "| `" + model.front().name + "` | " + shape_text(model.front().shape) + " |";
  const auto at = markdown.find(row);
  ASSERT_NE(at, std::string::npos) << row;
  markdown.replace(at, row.size(), "| `" + model.front().name + "` | [1, 2, 3] |");
  const std::vector<DocArchitecture> doc = parse_section(markdown, kHeading);
  ASSERT_FALSE(doc.empty());
  EXPECT_NE(doc.front().tensors.front().shape, model.front().shape);
}
