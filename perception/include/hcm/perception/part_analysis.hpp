// Part analysis from the mesh alone: symmetries (BOP convention), vacuum and parallel-jaw grasps, and the
// one grasp check that hand-written and generated grasps both pass.
//
// Everything works on a dense, seeded, area-uniform sample of the surface (PartSurface), so results are
// deterministic and independent of the mesh's tessellation. Lengths in metres, frame M of the mesh.
//
// Symmetries: candidate axes through the mesh centroid are the principal axes of the surface and the normals
// of its largest flat regions; an axis is a continuous symmetry when rotations by several unrelated angles
// map the surface onto itself, else the largest order n ∈ [2, 12] whose 2π/n rotation does. "Maps onto
// itself": every rotated sample lies within `tolerance` of the surface (point-to-plane to the nearest
// sample, whose normal must agree within 25°) and within 3 sample spacings of a sample (point-to-point).
// The result lists the whole discrete group (closed with a 2° / 1 mm tolerance: the axes are exact to a
// fraction of a degree only; a candidate that would make the group exceed 120 elements is a near miss and
// dropped), as BOP's models_info.json lists symmetries: continuous {axis, offset}, discrete as rigid
// transforms; with a continuous axis, at most one flip about a perpendicular axis.
//
// Vacuum grasps: surface points whose disc of the cup's radius is flat (every sample within the disc lies
// within `flatness` of the tangent plane, normals within 10°) and fully covered (no edge or hole under the
// cup), ranked by the distance of the contact to the centroid's projection (near the centre of mass holds
// best), at least a cup diameter apart. Jaw grasps: antipodal pairs — a sample and the first surface behind
// it along its inward normal, whose normal is opposed within 15° — with a width between the jaw's
// min_opening and the end effector's max_opening less its opening_margin, approached from the directions
// perpendicular to the closing axis whose fingers and tool body stay clear of the part.
//
// CheckVacuumGrasp / CheckJawGrasp: the contact lies on the surface with the surface's normal (within 30°),
// and the tool (cup or fingers, then body; EndEffectorGeometry) does not intersect the part itself.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "hcm/geometry/triangle_mesh.hpp"
#include "hcm/perception/workpiece_registry.hpp"

namespace hcm::perception {

// A seeded dense sample of a mesh's surface with a nearest-neighbour index (built once, queried often).
class PartSurface {
 public:
  // Throws std::invalid_argument for an empty mesh or one with zero area.
  explicit PartSurface(const geometry::TriangleMesh& mesh, int samples = 6000);
  ~PartSurface();
  PartSurface(const PartSurface&) = delete;
  PartSurface& operator=(const PartSurface&) = delete;

  const std::vector<Eigen::Vector3d>& points() const { return points_; }
  const std::vector<Eigen::Vector3d>& normals() const { return normals_; }
  double spacing() const { return spacing_; }  // m: mean distance between neighbouring samples
  Eigen::Vector3d centroid() const { return centroid_; }
  // Index of the nearest sample to q and its distance (m).
  int Nearest(const Eigen::Vector3d& q, double* distance) const;
  // Indices of the samples within `radius` of q.
  void Within(const Eigen::Vector3d& q, double radius, std::vector<int>* out) const;

 private:
  struct Index;
  std::vector<Eigen::Vector3d> points_, normals_;
  double spacing_ = 0.0;
  Eigen::Vector3d centroid_ = Eigen::Vector3d::Zero();
  std::unique_ptr<Index> index_;
};

struct FoundSymmetries {
  std::vector<Eigen::Isometry3d> discrete;  // the group's elements except the identity, X_MM
  std::vector<ContinuousSymmetry> continuous;
};

// `tolerance`: m; 0 = max(0.5 mm, 1 % of the diameter).
FoundSymmetries FindSymmetries(const PartSurface& surface, double diameter, double tolerance = 0.0);

struct GraspGenerationOptions {
  int max_vacuum = 12;
  int max_jaw = 16;
  double flatness = 0.0;       // m; 0 = max(0.3 mm, 4 % of the cup radius)
  double min_opening = 0.002;  // m: the narrowest part the jaw holds (its stroke is ee.max_opening)
};

std::vector<VacuumGrasp> GenerateVacuumGrasps(const PartSurface& surface, const EndEffectorGeometry& ee,
                                              const GraspGenerationOptions& options = {});
std::vector<ParallelJawGrasp> GenerateJawGrasps(const PartSurface& surface, const EndEffectorGeometry& ee,
                                                const GraspGenerationOptions& options = {});

// Replaces model->vacuum_grasps and jaw_grasps by ones generated from its mesh for its end_effector (the
// registry does this for a part whose grasps are not listed; a cell whose tool differs from the registry's
// does it again with its own). Sets grasps_generated.
void GenerateGrasps(WorkpieceModel* model, const GraspGenerationOptions& options = {});

// True when the grasp passes; otherwise *why says what fails (with mm values).
bool CheckVacuumGrasp(const PartSurface& surface, const EndEffectorGeometry& ee, const VacuumGrasp& grasp,
                      std::string* why = nullptr);
bool CheckJawGrasp(const PartSurface& surface, const EndEffectorGeometry& ee, const ParallelJawGrasp& grasp,
                   std::string* why = nullptr);

}  // namespace hcm::perception
