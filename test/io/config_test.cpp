#include <prenav/io/config.hpp>

#include <gtest/gtest.h>

#include <string>

namespace prenav::io {
namespace {

// Runs f, which must throw a ConfigError, and returns it for inspection.
template <typename F>
ConfigError expect_error(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError thrown";
  return ConfigError("", 0, "", "");
}

const char* kDoc =
    "name: test\n"         // line 1
    "rate_hz: 100\n"       // line 2
    "imu:\n"               // line 3
    "  sigma: -1\n"        // line 4
    "  tau_s: abc\n"       // line 5
    "  vec: [1, 2, 3]\n";  // line 6

TEST(Config, ReadsValues) {
  const ConfigNode root = ConfigNode::load_string(kDoc, "t.yaml");
  EXPECT_EQ(root.get_string("name"), "test");
  EXPECT_DOUBLE_EQ(root.get_positive("rate_hz"), 100.0);
  EXPECT_EQ(root.child("imu").get_vec3("vec"), Eigen::Vector3d(1, 2, 3));
  EXPECT_DOUBLE_EQ(root.get_double_or("absent", 4.5), 4.5);
}

TEST(Config, NegativeSigmaNamesFileLineAndKey) {
  const ConfigNode imu = ConfigNode::load_string(kDoc, "t.yaml").child("imu");
  const ConfigError e = expect_error([&] { imu.get_nonnegative("sigma"); });
  EXPECT_EQ(e.file(), "t.yaml");
  EXPECT_EQ(e.line(), 4);
  EXPECT_EQ(e.key(), "imu.sigma");
  EXPECT_NE(std::string(e.what()).find("t.yaml:4: imu.sigma"), std::string::npos) << e.what();
}

TEST(Config, WrongTypeNamesTheValue) {
  const ConfigNode imu = ConfigNode::load_string(kDoc, "t.yaml").child("imu");
  const ConfigError e = expect_error([&] { imu.get_double("tau_s"); });
  EXPECT_EQ(e.line(), 5);
  EXPECT_NE(std::string(e.what()).find("'abc'"), std::string::npos) << e.what();
}

TEST(Config, MissingKeyNamesTheMapping) {
  const ConfigNode imu = ConfigNode::load_string(kDoc, "t.yaml").child("imu");
  const ConfigError e = expect_error([&] { imu.get_double("rate"); });
  EXPECT_EQ(e.key(), "imu.rate");
  EXPECT_EQ(e.line(), 4);  // the mapping starts on the line of its first key
  EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos);
}

TEST(Config, UnknownKeySuggestsTheNearest) {
  const ConfigNode root = ConfigNode::load_string("rate_hz: 1\nrat_hz: 2\n", "u.yaml");
  root.get_double("rate_hz");
  const ConfigError e = expect_error([&] { root.finish(); });
  EXPECT_EQ(e.line(), 2);
  EXPECT_EQ(e.key(), "rat_hz");
  EXPECT_NE(std::string(e.what()).find("did you mean 'rate_hz'"), std::string::npos) << e.what();
}

TEST(Config, SyntaxErrorHasALine) {
  const ConfigError e =
      expect_error([] { ConfigNode::load_string("a: 1\nb: [1, 2\nc: 3\n", "s.yaml"); });
  EXPECT_EQ(e.file(), "s.yaml");
  EXPECT_GE(e.line(), 2);
}

TEST(Config, MissingFileIsAnError) {
  const ConfigError e = expect_error([] { ConfigNode::load_file("/nonexistent/x.yaml"); });
  EXPECT_EQ(e.file(), "/nonexistent/x.yaml");
}

TEST(Config, EditDistance) {
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3);
  EXPECT_EQ(edit_distance("", "abc"), 3);
  EXPECT_EQ(edit_distance("same", "same"), 0);
}

}  // namespace
}  // namespace prenav::io

namespace prenav::io {
namespace {

TEST(Config, NonScalarKeyIsRefusedWithItsLine) {
  // Found by fuzzing: a sequence as a key made the key lookups throw a yaml-cpp exception.
  const ConfigError e =
      expect_error([] { ConfigNode::load_string("a: 1\n? [x, y]\n: 2\n", "k.yaml"); });
  EXPECT_EQ(e.line(), 2);
  EXPECT_NE(std::string(e.what()).find("plain word"), std::string::npos) << e.what();
}

TEST(Config, RecursiveAliasIsRefusedNotFollowedForever) {
  // Found by fuzz_config (a stack overflow): an alias inside its own anchor makes the document
  // a cycle. It must be one located ConfigError.
  const ConfigError e =
      expect_error([] { ConfigNode::load_string("b: 2\na: &x [1, 2, *x]\n", "r.yaml"); });
  EXPECT_NE(std::string(e.what()).find("recursive alias"), std::string::npos) << e.what();
  EXPECT_EQ(e.file(), "r.yaml");
  EXPECT_EQ(e.key(), "a");
}

TEST(Config, DuplicateKeyIsRefused) {
  const ConfigError e =
      expect_error([] { ConfigNode::load_string("imu:\n  tau_s: 1\n  tau_s: 2\n", "d.yaml"); });
  EXPECT_EQ(e.line(), 3);
  EXPECT_EQ(e.key(), "imu.tau_s");
}

}  // namespace
}  // namespace prenav::io

namespace prenav::io {
namespace {

TEST(Config, TextThatIsNotUtf8IsRefusedWithItsLineAndKey) {
  // Issue 14: a description in Latin-1 passed validation, the ensemble ran, and only the JSON
  // writer refused it at the end. Refused at load, on the value's own line.
  const ConfigError e = expect_error([] {
    ConfigNode::load_string("scenario:\n  name: x\n  description: \"caf\xe9\"\n", "l.yaml");
  });
  EXPECT_EQ(e.line(), 3);
  EXPECT_EQ(e.key(), "scenario.description");
  EXPECT_NE(std::string(e.what()).find("UTF-8"), std::string::npos) << e.what();
  // In a key, and in a sequence, too.
  EXPECT_EQ(expect_error([] { ConfigNode::load_string("a: 1\nk\xff: 2\n", "k.yaml"); }).line(), 2);
  EXPECT_EQ(expect_error([] { ConfigNode::load_string("a: [x, \"\xc0\xaf\"]\n", "s.yaml"); }).key(),
            "a");
  // Well-formed UTF-8 (two, three and four bytes) is text like any other.
  const ConfigNode ok =
      ConfigNode::load_string("d: \"caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x9b\xa9\"\n", "ok.yaml");
  EXPECT_EQ(ok.get_string("d"), "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x9b\xa9");
  // Overlong forms, surrogates and code points above U+10FFFF are not.
  for (const char* bad :
       {"\"\xe0\x80\xaf\"", "\"\xed\xa0\x80\"", "\"\xf4\x90\x80\x80\"", "\"\xe2\x82\""}) {
    const std::string doc = std::string("d: ") + bad + "\n";
    EXPECT_EQ(expect_error([&] { ConfigNode::load_string(doc, "b.yaml"); }).key(), "d") << doc;
  }
}

TEST(Config, ADirectoryIsSaidToBeADirectory) {
  // Issue 14: a folder given as the config read as an empty document ("missing key").
  const ConfigError e = expect_error([] { ConfigNode::load_file(PRENAV_SOURCE_DIR "/config"); });
  EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  EXPECT_EQ(std::string(e.what()).find(":0"), std::string::npos) << e.what();
}

}  // namespace
}  // namespace prenav::io
