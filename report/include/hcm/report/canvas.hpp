// A small RGB raster canvas for report pictures (timelines, top views, detections over depth images), with
// a built-in 5×7 pixel font and PNG output. Deterministic: the same drawing calls give the same bytes.
//
// Coordinates: pixel (x, y) with x to the right and y down, origin at the top-left corner; drawing outside
// the canvas is clipped. Colours are 8-bit sRGB.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace hcm::report {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

namespace colors {
inline constexpr Rgb kWhite{255, 255, 255};
inline constexpr Rgb kBlack{0, 0, 0};
inline constexpr Rgb kGrey{150, 150, 150};
inline constexpr Rgb kLightGrey{225, 225, 225};
inline constexpr Rgb kRed{214, 39, 40};
inline constexpr Rgb kGreen{44, 160, 44};
inline constexpr Rgb kBlue{31, 119, 180};
inline constexpr Rgb kOrange{255, 127, 14};
inline constexpr Rgb kYellow{230, 200, 20};
inline constexpr Rgb kPurple{148, 103, 189};
}  // namespace colors

class Canvas {
 public:
  // Throws std::invalid_argument unless 1 <= width, height <= 16384.
  Canvas(int width, int height, Rgb background = colors::kWhite);

  int width() const { return width_; }
  int height() const { return height_; }
  Rgb at(int x, int y) const;  // asserts inside

  void Set(int x, int y, Rgb color);  // clipped
  void FillRect(int x0, int y0, int x1, int y1, Rgb color);  // inclusive corners, any order
  void Rect(int x0, int y0, int x1, int y1, Rgb color);      // outline
  void Line(double x0, double y0, double x1, double y1, Rgb color, int thickness = 1);
  void Circle(double cx, double cy, double radius, Rgb color, bool filled = false);
  // Text with the 5×7 font at integer `scale` (1 = 6 px per character incl. spacing, 8 px line height);
  // (x, y) is the top-left corner. Lowercase letters are drawn as capitals; unknown characters as '?'.
  void Text(int x, int y, std::string_view text, Rgb color, int scale = 1);
  static int TextWidth(std::string_view text, int scale = 1) { return static_cast<int>(text.size()) * 6 * scale; }

  // Writes an 8-bit RGB PNG. Throws std::runtime_error naming the path if it cannot be written.
  void WritePng(const std::string& path) const;

 private:
  int width_, height_;
  std::vector<Rgb> pixels_;
};

}  // namespace hcm::report
