// Frames that cannot be used (issue 21 N14, N17): one message naming the frame file once, its
// channels and bit depth said as such, its size against the size expected and by whom, and no
// libpng line of its own on stderr for a corrupt PNG.
#include <prenav/io/dataset.hpp>
#include <prenav/prenav.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace prenav::io;

fs::path work() {
  const fs::path d =
      fs::path(PRENAV_BINARY_DIR) / "test_output" / ("image_read_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

ImageRecord record_of(const fs::path& p, int line = 7) {
  ImageRecord r;
  r.path = p.string();
  r.line = line;
  return r;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

std::vector<char> bytes_of(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(f), {});
}

void write_bytes(const fs::path& p, const std::vector<char>& b) {
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(b.data(), static_cast<long>(b.size()));
}

TEST(ReadImage, AnRgbFrameIsSaidToHaveThreeChannelsOf8Bit) {
  const fs::path p = work() / "rgb.png";
  ASSERT_TRUE(cv::imwrite(p.string(), cv::Mat(24, 32, CV_8UC3, cv::Scalar(1, 2, 3))));
  DataIssue i;
  EXPECT_TRUE(read_image(record_of(p), "cam0/data.csv", cv::Size(32, 24), &i).empty());
  EXPECT_EQ(i.text(), "cam0/data.csv:7: " + p.string() +
                          ": must be single-channel 8 or 16 bit, got 3 channels of 8-bit");
  EXPECT_EQ(i.message.find("depth 0"), std::string::npos) << i.message;
}

TEST(ReadImage, ACorruptOrTruncatedPngIsOneLocatedMessageWithoutLibpngsLine) {
  const fs::path good = work() / "good.png";
  ASSERT_TRUE(cv::imwrite(good.string(), cv::Mat(24, 32, CV_8UC1, cv::Scalar(9))));
  const std::vector<char> b = bytes_of(good);
  ASSERT_GT(b.size(), 60u);
  std::vector<char> flipped = b, truncated(b.begin(), b.begin() + static_cast<long>(b.size() / 2));
  flipped[b.size() / 2] = static_cast<char>(flipped[b.size() / 2] ^ 0x5A);  // inside IDAT
  const fs::path bad = work() / "flipped.png", cut = work() / "truncated.png";
  write_bytes(bad, flipped);
  write_bytes(cut, truncated);
  for (const auto& [p, why] :
       {std::pair<fs::path, std::string>{bad, "a corrupt PNG"}, {cut, "a truncated PNG"}}) {
    DataIssue i;
    ::testing::internal::CaptureStderr();
    const cv::Mat m = read_image(record_of(p), "cam0/data.csv", cv::Size(32, 24), &i);
    const std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_TRUE(m.empty());
    EXPECT_EQ(i.kind, "bad_image");
    EXPECT_NE(i.text().find("cam0/data.csv:7: " + p.string() + ": cannot be decoded: " + why),
              std::string::npos)
        << i.text();
    EXPECT_EQ(err, "") << "stray output before the located message";
  }
  // The good one still decodes.
  DataIssue i;
  EXPECT_FALSE(read_image(record_of(good), "cam0/data.csv", cv::Size(32, 24), &i).empty());
}

TEST(PrenavLoadFrame, AWrongSizeNamesTheFrameOnceAndTheSizeAskedFor) {
  const fs::path p = work() / "small.png";
  ASSERT_TRUE(cv::imwrite(p.string(), cv::Mat(24, 30, CV_8UC1, cv::Scalar(1))));
  std::vector<std::uint8_t> pixels(32 * 24);
  ASSERT_EQ(prenav_load_frame(p.c_str(), pixels.data(), 32, 24, 32), PRENAV_ERROR_IO);
  const std::string e = prenav_last_error();
  EXPECT_EQ(e, "prenav_load_frame: " + p.string() + ": is 30x24, the caller expects 32x24");
  EXPECT_EQ(count(e, p.string()), 1u) << e;
  EXPECT_EQ(e.find("sensor.yaml"), std::string::npos) << e;
  // The right size loads.
  ASSERT_EQ(prenav_load_frame(p.c_str(), pixels.data(), 30, 24, 32), PRENAV_OK)
      << prenav_last_error();
  EXPECT_EQ(pixels[0], 1);
}

TEST(PrenavDestroy, NullIsANoOp) { prenav_destroy(nullptr); }

}  // namespace
