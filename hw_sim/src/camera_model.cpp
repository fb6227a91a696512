#include "hcm/hw_sim/camera_model.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

namespace hcm::hw_sim {

std::vector<Eigen::Vector3d> BackProject(const DepthImage& depth,
                                         const geometry::CameraIntrinsics& intrinsics,
                                         std::vector<Eigen::Vector2i>* pixels) {
  if (depth.width != intrinsics.width || depth.height != intrinsics.height) {
    throw std::invalid_argument("BackProject: depth image is " + std::to_string(depth.width) + "x" +
                                std::to_string(depth.height) + " but the intrinsics are " +
                                std::to_string(intrinsics.width) + "x" + std::to_string(intrinsics.height));
  }
  std::vector<Eigen::Vector3d> points;
  if (pixels) pixels->clear();
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      const float z = depth.at(u, v);
      if (!(z > 0.0f)) continue;
      points.push_back(intrinsics.RayThrough(u, v) * static_cast<double>(z));
      if (pixels) pixels->emplace_back(u, v);
    }
  }
  return points;
}

namespace {
void WritePgm16(const std::filesystem::path& path, int w, int h, const std::vector<std::uint16_t>& values) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(path.string() + ": cannot open for writing");
  out << "P5\n" << w << ' ' << h << "\n65535\n";
  std::vector<unsigned char> bytes(values.size() * 2);
  for (std::size_t i = 0; i < values.size(); ++i) {  // PGM is big-endian
    bytes[2 * i] = static_cast<unsigned char>(values[i] >> 8);
    bytes[2 * i + 1] = static_cast<unsigned char>(values[i] & 0xFF);
  }
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error(path.string() + ": write error");
}
}  // namespace

void WriteDepthPgm(const std::filesystem::path& path, const DepthImage& depth, double units_per_metre) {
  std::vector<std::uint16_t> values(depth.size());
  for (std::size_t i = 0; i < depth.size(); ++i) {
    const double d = std::round(static_cast<double>(depth.data[i]) * units_per_metre);
    values[i] = static_cast<std::uint16_t>(std::clamp(d, 0.0, 65535.0));
  }
  WritePgm16(path, depth.width, depth.height, values);
}

void WriteMaskPgm(const std::filesystem::path& path, const InstanceMask& mask) {
  WritePgm16(path, mask.width, mask.height, mask.data);
}

}  // namespace hcm::hw_sim
