// A small RGB raster canvas for report pictures (timelines, top views, detections over depth images), drawn
// with Cairo: anti-aliased lines and circles, text in a real font (DejaVu Sans through fontconfig), PNG
// output. Deterministic on one machine: the same drawing calls give the same bytes.
//
// Coordinates: pixel (x, y) with x to the right and y down, origin at the top-left corner; a line between
// (x0, y0) and (x1, y1) runs through those pixels' centres; drawing outside the canvas is clipped.
// Rectangles (FillRect, Rect) are pixel-exact (not anti-aliased). Colours are 8-bit sRGB.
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

  void Set(int x, int y, Rgb color);                         // clipped
  void FillRect(int x0, int y0, int x1, int y1, Rgb color);  // inclusive corners, any order
  void Rect(int x0, int y0, int x1, int y1, Rgb color);      // outline
  // dash > 0: dashed, dash px on and dash px off.
  void Line(double x0, double y0, double x1, double y1, Rgb color, int thickness = 1, double dash = 0.0);
  // A translucent rectangle between the corners (alpha in [0, 1]; anti-aliased edges).
  void FillRectAlpha(double x0, double y0, double x1, double y1, Rgb color, double alpha);
  void Circle(double cx, double cy, double radius, Rgb color, bool filled = false);
  // Text at `scale` (1 = an 11 px font); (x, y) is the top-left corner of the line (its ascent below y).
  void Text(int x, int y, std::string_view text, Rgb color, int scale = 1);
  // Width of `text` (its advance) and the height of a line at `scale`, in pixels.
  static int TextWidth(std::string_view text, int scale = 1);
  static int TextHeight(int scale = 1);
  // Writes an 8-bit RGB PNG. Throws std::runtime_error naming the path if it cannot be written.
  void WritePng(const std::string& path) const;

 private:
  int width_, height_;
  std::vector<std::uint32_t> pixels_;  // 0x00RRGGBB (Cairo's RGB24)
};

}  // namespace hcm::report
