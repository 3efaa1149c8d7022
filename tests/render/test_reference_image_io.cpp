// Image output: PNG compositing over the background, PNG and npy round trips.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "vobj/core/error.h"
#include "vobj/render/image/image_io.h"

using namespace vobj;
using namespace vobj::render;

namespace {
std::filesystem::path tmp(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / "vobj_image_io_test";
  std::filesystem::create_directories(d);
  return d / name;
}
}  // namespace

TEST(ImageIo, PngCompositesPremultipliedOverTheBackground) {
  Image img(3, 1);
  img.at(0, 0) = {0.5f, 0.25f, 0.0f, 0.5f};  // half-covered orange-ish
  img.at(1, 0) = {0.0f, 0.0f, 0.0f, 0.0f};   // empty: the background
  img.at(2, 0) = {std::nanf(""), 2.0f, 0.1f, 1.0f};
  const glm::vec4 bg{0.2f, 0.4f, 1.0f, 1.0f};
  const Rgba8Image o = toRgba8(img, bg);
  // C = premult + (1 - a) * bg.rgb * bg.a; A = 1 with an opaque background.
  EXPECT_EQ(o.at(0, 0)[0], std::lround(255 * (0.5 + 0.5 * 0.2)));
  EXPECT_EQ(o.at(0, 0)[1], std::lround(255 * (0.25 + 0.5 * 0.4)));
  EXPECT_EQ(o.at(0, 0)[2], std::lround(255 * (0.0 + 0.5 * 1.0)));
  EXPECT_EQ(o.at(0, 0)[3], 255);
  EXPECT_EQ(o.at(1, 0)[0], std::lround(255 * 0.2));
  EXPECT_EQ(o.at(1, 0)[2], 255);
  EXPECT_EQ(o.at(2, 0)[0], 0);    // NaN counts as 0
  EXPECT_EQ(o.at(2, 0)[1], 255);  // clamped
  // A transparent background keeps the image's own coverage and unpremultiplies.
  const Rgba8Image t = toRgba8(img, {1, 1, 1, 0});
  EXPECT_EQ(t.at(0, 0)[3], 128);
  EXPECT_EQ(t.at(0, 0)[0], 255);  // 0.5 / 0.5
  EXPECT_EQ(t.at(0, 0)[1], 128);  // 0.25 / 0.5
  EXPECT_EQ(t.at(1, 0)[3], 0);
}

TEST(ImageIo, PngRoundTrips) {
  Rgba8Image a;
  a.width = 5;
  a.height = 3;
  for (int i = 0; i < 5 * 3 * 4; ++i) a.rgba.push_back(std::uint8_t(i * 17 % 256));
  writePng(tmp("a.png"), a);
  const Rgba8Image b = readPng(tmp("a.png"));
  EXPECT_EQ(b.width, 5);
  EXPECT_EQ(b.height, 3);
  EXPECT_EQ(b.rgba, a.rgba);
  const ImageDifference d = compareImages(a, b);
  EXPECT_EQ(d.rmse, 0.0);
  EXPECT_EQ(d.maxAbs, 0);
}

TEST(ImageIo, CompareImagesMeasuresRmseInEightBitUnits) {
  Rgba8Image a;
  a.width = 2;
  a.height = 1;
  a.rgba = {0, 0, 0, 255, 10, 10, 10, 255};
  Rgba8Image b = a;
  b.rgba[4] = 14;  // one channel of 8 off by 4
  const ImageDifference d = compareImages(a, b);
  EXPECT_DOUBLE_EQ(d.rmse, std::sqrt(16.0 / 8.0));
  EXPECT_EQ(d.maxAbs, 4);
  EXPECT_EQ(d.pixelsDiffering, 1u);
  EXPECT_EQ(differenceImage(a, b).at(1, 0)[0], 16);
  b.width = 1;
  EXPECT_THROW(compareImages(a, b), ArgumentError);
}

TEST(ImageIo, NpyRoundTripsBitExactWithAVersion1Header) {
  Image img(7, 3);
  for (std::size_t i = 0; i < img.pixels.size(); ++i)
    img.pixels[i] = glm::vec4(float(i), 0.1f * float(i), -1.0f, 0.5f);
  writeNpy(tmp("a.npy"), img);
  std::ifstream in(tmp("a.npy"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 10u);
  EXPECT_EQ(bytes.substr(0, 6), "\x93NUMPY");
  EXPECT_EQ(bytes[6], 1);
  EXPECT_EQ(bytes[7], 0);
  const std::size_t headerLen = std::uint8_t(bytes[8]) | (std::size_t(std::uint8_t(bytes[9])) << 8);
  EXPECT_EQ((10 + headerLen) % 64, 0u);
  EXPECT_NE(bytes.find("'shape': (3, 7, 4)"), std::string::npos);
  EXPECT_EQ(bytes.size(), 10 + headerLen + 7 * 3 * 4 * 4);
  const Image back = readNpy(tmp("a.npy"));
  ASSERT_EQ(back.width, 7);
  ASSERT_EQ(back.height, 3);
  EXPECT_EQ(0, std::memcmp(back.pixels.data(), img.pixels.data(), img.pixels.size() * sizeof(glm::vec4)));
}

TEST(ImageIo, BadFilesAreIoErrors) {
  { std::ofstream(tmp("junk.png")) << "not a png"; }
  EXPECT_THROW(readPng(tmp("junk.png")), IoError);
  EXPECT_THROW(readNpy(tmp("junk.png")), IoError);
  EXPECT_THROW(readPng(tmp("missing.png")), IoError);
  Rgba8Image a;
  a.width = a.height = 1;
  a.rgba = {1, 2, 3, 4};
  EXPECT_THROW(writePng("/nonexistent-dir/x.png", a), IoError);
}
