#include "hcm/report/canvas.hpp"

#include <gtest/gtest.h>
#include <png.h>

#include <cstdio>
#include <filesystem>

namespace hcm::report {
namespace {

// Reads a PNG back with libpng (independently of the writer's code path) into RGB rows.
std::vector<Rgb> ReadPng(const std::string& path, int* w, int* h) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  EXPECT_TRUE(png_image_begin_read_from_file(&image, path.c_str()));
  image.format = PNG_FORMAT_RGB;
  std::vector<Rgb> pixels(PNG_IMAGE_SIZE(image) / 3);
  EXPECT_TRUE(png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr));
  *w = static_cast<int>(image.width);
  *h = static_cast<int>(image.height);
  return pixels;
}

TEST(Canvas, DrawsClipsAndRoundTripsThroughPng) {
  Canvas canvas(40, 20, colors::kWhite);
  canvas.FillRect(2, 2, 5, 4, colors::kRed);
  canvas.Line(0, 19, 39, 19, colors::kBlue);
  canvas.Set(-1, -1, colors::kBlack);                 // clipped, no crash
  canvas.FillRect(35, 15, 100, 100, colors::kGreen);  // partly outside
  EXPECT_EQ(canvas.at(3, 3), colors::kRed);
  EXPECT_EQ(canvas.at(6, 3), colors::kWhite);
  EXPECT_EQ(canvas.at(20, 19), colors::kBlue);
  EXPECT_EQ(canvas.at(39, 15), colors::kGreen);
  const std::string path = (std::filesystem::temp_directory_path() / "hcm_canvas_test.png").string();
  canvas.WritePng(path);
  int w = 0, h = 0;
  const auto pixels = ReadPng(path, &w, &h);
  ASSERT_EQ(w, 40);
  ASSERT_EQ(h, 20);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) ASSERT_EQ(pixels[y * w + x], canvas.at(x, y)) << x << "," << y;
  }
  std::filesystem::remove(path);
}

TEST(Canvas, TextIsDrawnInAProportionalFontInsideItsBox) {
  Canvas canvas(80, 30);
  const int w = Canvas::TextWidth("Hg1"), h = Canvas::TextHeight();
  canvas.Text(5, 5, "Hg1", colors::kBlack);
  int inside = 0, outside = 0;
  for (int y = 0; y < canvas.height(); ++y)
    for (int x = 0; x < canvas.width(); ++x) {
      const bool ink = canvas.at(x, y).r < 128;
      const bool in_box = x >= 5 && x < 5 + w + 1 && y >= 5 && y < 5 + h + 1;
      (in_box ? inside : outside) += ink;
    }
  EXPECT_GT(inside, 20);
  EXPECT_EQ(outside, 0);
  EXPECT_GT(h, 8);
  EXPECT_LT(Canvas::TextWidth("iii"), Canvas::TextWidth("WWW"));
  EXPECT_GT(Canvas::TextWidth("abc", 2), Canvas::TextWidth("abc", 1) * 3 / 2);
}

TEST(Canvas, DashedLinesLeaveGaps) {
  Canvas canvas(40, 5);
  canvas.Line(0, 2, 39, 2, colors::kRed, 1, 4.0);
  EXPECT_EQ(canvas.at(1, 2), colors::kRed);
  EXPECT_EQ(canvas.at(6, 2), colors::kWhite);
  EXPECT_EQ(canvas.at(9, 2), colors::kRed);
}

TEST(Canvas, ErrorsAreSpecific) {
  try {
    Canvas canvas(0, 5);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "Canvas: size 0x5 outside 1..16384");
  }
  Canvas canvas(4, 4);
  try {
    canvas.WritePng("/nonexistent-dir/x.png");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "/nonexistent-dir/x.png: cannot open for writing");
  }
}

}  // namespace
}  // namespace hcm::report
