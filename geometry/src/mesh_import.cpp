// Mesh files read through Assimp (see mesh_io.hpp). This is the only file that includes Assimp.
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <system_error>

#include "hcm/geometry/mesh_io.hpp"

namespace hcm::geometry {
namespace {

[[noreturn]] void Fail(const std::filesystem::path& path, const std::string& what) {
  throw MeshIoError(path.string() + ": " + what);
}

// Welds corners with bit-identical positions over every mesh of the scene: STL stores each triangle's
// corners separately and Assimp keeps per-face normals apart, but collision queries (FCL's BVH, the sphere
// cover, volume) want one vertex per position.
class VertexWelder {
 public:
  std::int32_t Index(const aiVector3D& p) {
    const std::array<float, 3> key = {p.x, p.y, p.z};
    auto [it, inserted] = index_.emplace(key, static_cast<std::int32_t>(vertices_.size()));
    if (inserted) vertices_.emplace_back(p.x, p.y, p.z);
    return it->second;
  }
  std::vector<Eigen::Vector3d> TakeVertices() { return std::move(vertices_); }

 private:
  std::map<std::array<float, 3>, std::int32_t> index_;
  std::vector<Eigen::Vector3d> vertices_;
};

// Assimp takes an STL whose size does not match its binary header for ASCII, and then reports an ASCII
// problem; a file with binary bytes in its first 512 is more likely a truncated binary STL: say so.
std::string BinaryStlHint(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".stl") return "";
  std::ifstream in(path, std::ios::binary);
  std::string head(512, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  if (head.size() < 84) return " (shorter than a binary STL's 84-byte header)";
  const bool binary_bytes = std::any_of(
      head.begin(), head.end(), [](char c) { return c == '\0' || static_cast<unsigned char>(c) > 126; });
  if (!binary_bytes) return "";
  std::uint32_t count = 0;
  std::memcpy(&count, head.data() + 80, sizeof(count));
  const std::uintmax_t expected = 84 + 50 * static_cast<std::uintmax_t>(count);
  const std::uintmax_t size = std::filesystem::file_size(path);
  if (expected == size) return "";
  return " (as binary STL: its header declares " + std::to_string(count) + " triangles, " +
         std::to_string(expected) + " bytes, but the file has " + std::to_string(size) +
         " bytes: truncated?)";
}

}  // namespace

TriangleMesh ReadMeshWithAssimp(const std::filesystem::path& path, double unit_scale) {
  if (!std::isfinite(unit_scale) || unit_scale <= 0.0) {
    Fail(path, "unit_scale must be finite and > 0, got " + std::to_string(unit_scale));
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    Fail(path, "cannot open file (does it exist and is it readable?)");
  }
  Assimp::Importer importer;
  // ROS tools treat a DAE's <up_axis> as decoration (URDF meshes are authored in the link frame) but honour
  // its <unit meter=...>; Assimp applies the unit to the root node, which PreTransformVertices bakes in.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  const unsigned flags =
      aiProcess_Triangulate | aiProcess_PreTransformVertices | aiProcess_ValidateDataStructure;
  const aiScene* scene = importer.ReadFile(path.string(), flags);
  if (scene == nullptr) {
    Fail(path, std::string("Assimp could not read it: ") + importer.GetErrorString() + BinaryStlHint(path));
  }
  if ((scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0) {
    Fail(path, "Assimp read it only partially (the scene is flagged incomplete)");
  }
  VertexWelder welder;
  std::vector<TriangleMesh::Face> faces;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines (no volume); Triangulate split the polygons
      TriangleMesh::Face out;
      for (int k = 0; k < 3; ++k) {
        const aiVector3D& corner = mesh->mVertices[face.mIndices[k]];
        if (!std::isfinite(corner.x) || !std::isfinite(corner.y) || !std::isfinite(corner.z)) {
          Fail(path,
               "mesh " + std::to_string(m) + ", face " + std::to_string(f) + ": a corner is not finite");
        }
        out[k] = welder.Index(corner);
      }
      faces.push_back(out);
    }
  }
  if (faces.empty()) Fail(path, "the file contains no triangles (only points, lines or nothing)");
  std::vector<Eigen::Vector3d> vertices = welder.TakeVertices();
  for (Eigen::Vector3d& v : vertices) v *= unit_scale;
  return TriangleMesh(std::move(vertices), std::move(faces));
}

}  // namespace hcm::geometry
