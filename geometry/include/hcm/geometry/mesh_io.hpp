// Reading and writing triangle meshes: PLY (ASCII and binary little-endian) and OFF.
//
// Units: files store numbers in whatever unit their author used; readers multiply every coordinate by
// `unit_scale` to get metres (1.0 for a file in metres, 1e-3 for one in millimetres, as most part models
// and the BOP datasets are). Writers write metres unchanged.
//
// What is read
// - PLY: the `vertex` element's x, y, z properties (any numeric type; other vertex properties such as
//   normals or colours are skipped) and the `face` element's `vertex_indices` (or `vertex_index`) list
//   property. Other elements are skipped (in binary files their properties are parsed to skip them).
//   Polygons with more than 3 corners are fan-triangulated (corner 0, i, i+1), which is exact for convex
//   polygons. Binary big-endian files are rejected (never met in practice; say so if you need them).
// - OFF: the "OFF" keyword, counts line (vertices faces edges), vertices, then faces "n i0 i1 ...";
//   anything after the n indices on a face line (a colour) is ignored; '#' starts a comment.
//
// Errors: every problem throws MeshIoError whose message starts with the file path and names the line
// ("file.ply:7: ...") for text parts or the element and index ("file.ply: vertex 12 of 100: ...") for
// binary data: a missing file, an unknown keyword, an unsupported property type, a truncated file, a
// non-numeric value, a face index out of range, a face with fewer than 3 corners.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

#include "hcm/geometry/triangle_mesh.hpp"

namespace hcm::geometry {

class MeshIoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class PlyFormat { kAscii, kBinaryLittleEndian };

/// Reads a PLY file; coordinates are multiplied by unit_scale (must be finite and > 0).
TriangleMesh ReadPly(const std::filesystem::path& path, double unit_scale = 1.0);
/// Reads an OFF file; coordinates are multiplied by unit_scale (must be finite and > 0).
TriangleMesh ReadOff(const std::filesystem::path& path, double unit_scale = 1.0);
/// Reads by extension (.ply or .off, case-insensitive); throws MeshIoError for any other extension.
TriangleMesh ReadMesh(const std::filesystem::path& path, double unit_scale = 1.0);

/// Writes vertices as float64 ("double") and faces as a uchar-counted int32 list, so a round trip is exact.
/// ASCII writes 17 significant digits (also exact).
void WritePly(const std::filesystem::path& path, const TriangleMesh& mesh,
              PlyFormat format = PlyFormat::kBinaryLittleEndian);
/// Writes an OFF file with 17 significant digits (exact round trip).
void WriteOff(const std::filesystem::path& path, const TriangleMesh& mesh);

}  // namespace hcm::geometry
