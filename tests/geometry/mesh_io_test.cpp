#include "hcm/geometry/mesh_io.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "hcm/geometry/primitives.hpp"

namespace hcm::geometry {
namespace {

namespace fs = std::filesystem;

fs::path DataDir() { return fs::path(HCM_SOURCE_DIR) / "tests/data/geometry"; }

fs::path TempPath(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "hcm_geometry_mesh_io_test";
  fs::create_directories(dir);
  return dir / name;
}

// The message of the MeshIoError `read` throws ("" if it does not throw).
template <typename F>
std::string ErrorOf(F&& read) {
  try {
    read();
  } catch (const MeshIoError& e) {
    return e.what();
  }
  return "";
}

void ExpectSameMesh(const TriangleMesh& a, const TriangleMesh& b) {
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  ASSERT_EQ(a.num_faces(), b.num_faces());
  for (std::size_t i = 0; i < a.num_vertices(); ++i) EXPECT_EQ(a.vertices()[i], b.vertices()[i]) << i;
  for (std::size_t f = 0; f < a.num_faces(); ++f) EXPECT_EQ(a.faces()[f], b.faces()[f]) << f;
}

TEST(MeshIoTest, PlyBinaryRoundTripIsExact) {
  const TriangleMesh mesh = MakeHexNut(0.013, 0.0065, 0.004, 5);
  const fs::path p = TempPath("nut_bin.ply");
  WritePly(p, mesh, PlyFormat::kBinaryLittleEndian);
  ExpectSameMesh(mesh, ReadPly(p));
  ExpectSameMesh(mesh, ReadMesh(p));
}

TEST(MeshIoTest, PlyAsciiRoundTripIsExact) {
  const TriangleMesh mesh = MakeSphere(0.0123456789, 17, 9);
  const fs::path p = TempPath("sphere_ascii.ply");
  WritePly(p, mesh, PlyFormat::kAscii);
  ExpectSameMesh(mesh, ReadPly(p));
}

TEST(MeshIoTest, OffRoundTripIsExact) {
  const TriangleMesh mesh = MakeLBracket(0.05, 0.04, 0.03, 0.004);
  const fs::path p = TempPath("bracket.off");
  WriteOff(p, mesh);
  ExpectSameMesh(mesh, ReadOff(p));
  ExpectSameMesh(mesh, ReadMesh(p));
}

TEST(MeshIoTest, UnitScaleConvertsMillimetres) {
  const TriangleMesh mesh = MakeBox({10.0, 20.0, 30.0});  // "millimetres"
  const fs::path p = TempPath("box_mm.ply");
  WritePly(p, mesh);
  const TriangleMesh m = ReadPly(p, 1e-3);
  EXPECT_NEAR(m.Volume(), 10.0 * 20.0 * 30.0 * 1e-9, 1e-15);
  EXPECT_NEAR(m.BoundingBox().Size().z(), 0.030, 1e-15);
}

TEST(MeshIoTest, PlySkipsExtraPropertiesAndElementsAndTriangulatesPolygons) {
  // CRLF line ends, normals and colour on vertices, a flags property before the index list, uint indices,
  // an extra element after the faces, coordinates in millimetres.
  const TriangleMesh m = ReadPly(DataDir() / "quad_mm_extras.ply", 1e-3);
  ASSERT_EQ(m.num_vertices(), 4u);
  ASSERT_EQ(m.num_faces(), 2u);  // the quad, fan-triangulated
  EXPECT_NEAR(m.SurfaceArea(), 1.0, 1e-12);
  EXPECT_EQ(m.vertices()[2], Eigen::Vector3d(1.0, 1.0, 0.0));
  EXPECT_EQ(m.FaceNormal(0), Eigen::Vector3d::UnitZ());
}

TEST(MeshIoTest, BinaryPlyWithMixedTypesAndExtraElement) {
  // Hand-built: float vertices with an extra uchar, a face list with a ushort count and short indices,
  // then an element that is skipped.
  const fs::path p = TempPath("mixed.ply");
  {
    std::ofstream out(p, std::ios::binary);
    out << "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty uchar tag\n"
           "property float y\nproperty float z\nelement face 1\nproperty list ushort short vertex_indices\n"
           "element extra 2\nproperty list uchar double values\nend_header\n";
    auto put = [&](const auto& v) { out.write(reinterpret_cast<const char*>(&v), sizeof(v)); };
    const float xyz[3][3] = {{0, 0, 0}, {2, 0, 0}, {0, 3, 0}};
    for (const auto& v : xyz) {
      put(v[0]);
      put(std::uint8_t{9});
      put(v[1]);
      put(v[2]);
    }
    put(std::uint16_t{3});
    for (std::int16_t i : {0, 1, 2}) put(i);
    for (int e = 0; e < 2; ++e) {
      put(std::uint8_t{2});
      put(1.0);
      put(2.0);
    }
  }
  const TriangleMesh m = ReadPly(p);
  ASSERT_EQ(m.num_faces(), 1u);
  EXPECT_EQ(m.vertices()[2], Eigen::Vector3d(0, 3, 0));
  EXPECT_DOUBLE_EQ(m.SurfaceArea(), 3.0);
}

TEST(MeshIoTest, OffWithCommentsColoursAndPolygons) {
  const TriangleMesh m = ReadOff(DataDir() / "quad.off");
  EXPECT_EQ(m.num_faces(), 2u);
  EXPECT_NEAR(m.SurfaceArea(), 1.0, 1e-15);
}

TEST(MeshIoTest, MissingFileNamesThePath) {
  const std::string msg = ErrorOf([] { ReadPly("/nonexistent/part.ply"); });
  EXPECT_EQ(msg, "/nonexistent/part.ply: cannot open file (does it exist and is it readable?)");
  EXPECT_NE(ErrorOf([] { ReadOff("/nonexistent/part.off"); }).find("/nonexistent/part.off: cannot open"),
            std::string::npos);
}

TEST(MeshIoTest, UnknownExtensionAndBadScale) {
  EXPECT_EQ(ErrorOf([] { ReadMesh("part.stl"); }),
            "part.stl: unknown mesh file extension '.stl' (supported: .ply, .off)");
  EXPECT_EQ(ErrorOf([] { ReadPly(DataDir() / "quad.off", 0.0); }),
            (DataDir() / "quad.off").string() + ": unit_scale must be finite and > 0, got 0.000000");
}

struct BadFile {
  const char* name;
  const char* message;  // after "<path>"
};

void PrintTo(const BadFile& f, std::ostream* os) { *os << f.name; }

class MalformedFileTest : public ::testing::TestWithParam<BadFile> {};

TEST_P(MalformedFileTest, RejectedWithItsMessage) {
  const fs::path p = DataDir() / GetParam().name;
  ASSERT_TRUE(fs::exists(p)) << p;
  const std::string msg = ErrorOf([&] { ReadMesh(p); });
  EXPECT_EQ(msg, p.string() + GetParam().message);
}

INSTANTIATE_TEST_SUITE_P(
    Files, MalformedFileTest,
    ::testing::Values(
        BadFile{"bad_magic.ply", ":1: not a PLY file (the first line must be 'ply')"},
        BadFile{"unsupported_type.ply", ":4: unsupported property type 'float128'"},
        BadFile{"truncated.ply", ": face 0 of 1: unexpected end of file (truncated?)"},
        BadFile{"bad_index.ply", ":13: face 0 of 1: vertex index 7 out of range (the file has 3 vertices)"},
        BadFile{"not_a_number.ply", ":9: vertex 1 of 3: 'abc' is not a number"},
        BadFile{"big_endian.ply",
                ":2: binary_big_endian PLY is not supported (convert to ascii or binary_little_endian)"},
        BadFile{"missing_z.ply", ":3: element 'vertex' lacks one of the properties x, y, z"},
        BadFile{"no_end_header.ply", ":8: header ends without 'end_header'"},
        BadFile{"two_corner_face.ply", ":13: face 0 of 1: face has 2 corners (need at least 3)"},
        BadFile{"bad_magic.off", ":1: not an OFF file (expected 'OFF', got 'OFX')"},
        BadFile{"truncated.off", ": unexpected end of file while reading vertex 2 of 3 (truncated?)"},
        BadFile{"bad_index.off", ":6: face 0 of 1: vertex index 3 out of range (the file has 3 vertices)"},
        BadFile{"two_corner_face.off", ":6: face 0 of 1: face has 2 corners (need at least 3)"}),
    [](const ::testing::TestParamInfo<BadFile>& param_info) {
      std::string n = param_info.param.name;
      for (char& c : n) c = std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
      return n;
    });

TEST(MeshIoTest, TruncatedBinaryPlyNamesTheElement) {
  const TriangleMesh mesh = MakeBox({1, 1, 1});
  const fs::path good = TempPath("box.ply"), bad = TempPath("box_truncated.ply");
  WritePly(good, mesh);
  const auto size = fs::file_size(good);
  fs::copy_file(good, bad, fs::copy_options::overwrite_existing);
  fs::resize_file(bad, size - 20);  // cuts into the last faces
  EXPECT_EQ(
      ErrorOf([&] { ReadPly(bad); }),
      bad.string() + ": face 10 of 12: truncated data (file ends at byte " + std::to_string(size - 20) + ")");
  fs::resize_file(bad, size - 12 * 13 - 30);  // cuts into the vertices
  EXPECT_EQ(ErrorOf([&] { ReadPly(bad); }), bad.string() +
                                                ": vertex 6 of 8: truncated data (file ends at byte " +
                                                std::to_string(size - 12 * 13 - 30) + ")");
}

}  // namespace
}  // namespace hcm::geometry
