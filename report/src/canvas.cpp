#include "hcm/report/canvas.hpp"

#include <cairo.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <memory>
#include <stdexcept>

namespace hcm::report {
namespace {

constexpr const char* kFontFamily = "DejaVu Sans";

// A Cairo context drawing into the canvas' pixels (CAIRO_FORMAT_RGB24: one native-endian 0x00RRGGBB word
// per pixel), destroyed with the scope.
struct Context {
  Context(std::vector<std::uint32_t>& pixels, int width, int height) {
    surface = cairo_image_surface_create_for_data(reinterpret_cast<unsigned char*>(pixels.data()),
                                                  CAIRO_FORMAT_RGB24, width, height, width * 4);
    cr = cairo_create(surface);
  }
  ~Context() {
    cairo_destroy(cr);
    cairo_surface_flush(surface);
    cairo_surface_destroy(surface);
  }
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  void Color(Rgb c) { cairo_set_source_rgb(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0); }
  cairo_surface_t* surface;
  cairo_t* cr;
};

void UseFont(cairo_t* cr, int scale) {
  cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 11.0 * std::max(1, scale));
}

std::uint32_t Pack(Rgb c) { return (std::uint32_t{c.r} << 16) | (std::uint32_t{c.g} << 8) | c.b; }

}  // namespace

Canvas::Canvas(int width, int height, Rgb background) : width_(width), height_(height) {
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
    throw std::invalid_argument("Canvas: size " + std::to_string(width) + "x" + std::to_string(height) +
                                " outside 1..16384");
  pixels_.assign(static_cast<size_t>(width) * height, Pack(background));
}

Rgb Canvas::at(int x, int y) const {
  assert(x >= 0 && y >= 0 && x < width_ && y < height_);
  const std::uint32_t p = pixels_[static_cast<size_t>(y) * width_ + x];
  return {static_cast<std::uint8_t>(p >> 16), static_cast<std::uint8_t>(p >> 8),
          static_cast<std::uint8_t>(p)};
}

void Canvas::Set(int x, int y, Rgb color) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
  pixels_[static_cast<size_t>(y) * width_ + x] = Pack(color);
}

void Canvas::FillRect(int x0, int y0, int x1, int y1, Rgb color) {
  Context c(pixels_, width_, height_);
  cairo_set_antialias(c.cr, CAIRO_ANTIALIAS_NONE);
  c.Color(color);
  cairo_rectangle(c.cr, std::min(x0, x1), std::min(y0, y1), std::abs(x1 - x0) + 1, std::abs(y1 - y0) + 1);
  cairo_fill(c.cr);
}

void Canvas::FillRectAlpha(double x0, double y0, double x1, double y1, Rgb color, double alpha) {
  Context c(pixels_, width_, height_);
  cairo_set_source_rgba(c.cr, color.r / 255.0, color.g / 255.0, color.b / 255.0, std::clamp(alpha, 0.0, 1.0));
  cairo_rectangle(c.cr, std::min(x0, x1), std::min(y0, y1), std::abs(x1 - x0), std::abs(y1 - y0));
  cairo_fill(c.cr);
}

void Canvas::Rect(int x0, int y0, int x1, int y1, Rgb color) {
  Context c(pixels_, width_, height_);
  cairo_set_antialias(c.cr, CAIRO_ANTIALIAS_NONE);
  c.Color(color);
  cairo_set_line_width(c.cr, 1.0);
  // Pixel centres: the outline covers exactly the corner rows and columns.
  cairo_rectangle(c.cr, std::min(x0, x1) + 0.5, std::min(y0, y1) + 0.5, std::abs(x1 - x0), std::abs(y1 - y0));
  cairo_stroke(c.cr);
}

void Canvas::Line(double x0, double y0, double x1, double y1, Rgb color, int thickness, double dash) {
  Context c(pixels_, width_, height_);
  c.Color(color);
  cairo_set_line_width(c.cr, std::max(1, thickness));
  cairo_set_line_cap(c.cr, CAIRO_LINE_CAP_BUTT);
  if (dash > 0) cairo_set_dash(c.cr, &dash, 1, 0.0);
  // (x, y) name pixels: their centres are at +0.5.
  cairo_move_to(c.cr, x0 + 0.5, y0 + 0.5);
  cairo_line_to(c.cr, x1 + 0.5, y1 + 0.5);
  cairo_stroke(c.cr);
}

void Canvas::Circle(double cx, double cy, double radius, Rgb color, bool filled) {
  Context c(pixels_, width_, height_);
  c.Color(color);
  cairo_arc(c.cr, cx + 0.5, cy + 0.5, std::max(0.5, radius), 0, 2 * M_PI);
  if (filled) {
    cairo_fill(c.cr);
  } else {
    cairo_set_line_width(c.cr, 1.0);
    cairo_stroke(c.cr);
  }
}

void Canvas::Text(int x, int y, std::string_view text, Rgb color, int scale) {
  Context c(pixels_, width_, height_);
  UseFont(c.cr, scale);
  cairo_font_extents_t font;
  cairo_font_extents(c.cr, &font);
  c.Color(color);
  cairo_move_to(c.cr, x, y + font.ascent);
  const std::string s(text);
  cairo_show_text(c.cr, s.c_str());
}

int Canvas::TextWidth(std::string_view text, int scale) {
  std::vector<std::uint32_t> pixel(1);
  Context c(pixel, 1, 1);
  UseFont(c.cr, scale);
  cairo_text_extents_t extents;
  const std::string s(text);
  cairo_text_extents(c.cr, s.c_str(), &extents);
  return static_cast<int>(std::ceil(extents.x_advance));
}

int Canvas::TextHeight(int scale) {
  std::vector<std::uint32_t> pixel(1);
  Context c(pixel, 1, 1);
  UseFont(c.cr, scale);
  cairo_font_extents_t font;
  cairo_font_extents(c.cr, &font);
  return static_cast<int>(std::ceil(font.ascent + font.descent));
}

void Canvas::WritePng(const std::string& path) const {
  std::vector<std::uint32_t> copy = pixels_;
  cairo_surface_t* surface = cairo_image_surface_create_for_data(
      reinterpret_cast<unsigned char*>(copy.data()), CAIRO_FORMAT_RGB24, width_, height_, width_ * 4);
  const cairo_status_t status = cairo_surface_write_to_png(surface, path.c_str());
  cairo_surface_destroy(surface);
  if (status == CAIRO_STATUS_WRITE_ERROR) throw std::runtime_error(path + ": cannot open for writing");
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(path + ": cannot write the PNG (" + cairo_status_to_string(status) + ")");
}

}  // namespace hcm::report
