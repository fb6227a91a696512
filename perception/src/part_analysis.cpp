#include "hcm/perception/part_analysis.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "kd_tree.hpp"

namespace hcm::perception {

struct PartSurface::Index {
  internal::KdTree tree;
};

PartSurface::PartSurface(const geometry::TriangleMesh& mesh, int samples) : index_(std::make_unique<Index>()) {
  if (mesh.empty()) throw std::invalid_argument("PartSurface: the mesh has no faces");
  const double area = mesh.SurfaceArea();
  if (!(area > 0)) throw std::invalid_argument("PartSurface: the mesh has zero area");
  const geometry::SurfaceSamples s = mesh.SampleSurface(static_cast<std::size_t>(std::max(100, samples)), 7);
  points_ = s.points;
  normals_ = s.normals;
  spacing_ = std::sqrt(area / static_cast<double>(points_.size()));
  centroid_ = mesh.Centroid();
  index_->tree.Build(&points_);
}

PartSurface::~PartSurface() = default;

int PartSurface::Nearest(const Eigen::Vector3d& q, double* distance) const {
  double d2 = 0;
  const int i = index_->tree.Nearest(q, std::numeric_limits<double>::infinity(), &d2);
  if (distance) *distance = std::sqrt(d2);
  return i;
}

void PartSurface::Within(const Eigen::Vector3d& q, double radius, std::vector<int>* out) const {
  index_->tree.Radius(q, radius, out);
}

namespace {

std::string Mm(double m) {
  std::ostringstream os;
  os.precision(3);
  os << m * 1e3 << " mm";
  return os.str();
}

Eigen::Isometry3d RotationAbout(const Eigen::Vector3d& axis, const Eigen::Vector3d& point, double angle) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  X.translation() = point - X.linear() * point;
  return X;
}

// Whether X maps the sampled surface onto itself (see the header). Stops at the first sample beyond the
// allowed failures, so a wrong candidate costs a few dozen queries.
bool MapsOntoItself(const PartSurface& s, const Eigen::Isometry3d& X, double tolerance) {
  const auto& p = s.points();
  const auto& n = s.normals();
  const std::size_t stride = std::max<std::size_t>(1, p.size() / 2000);
  const std::size_t tested = (p.size() + stride - 1) / stride;
  const std::size_t allowed = tested / 50;  // 2 %: samples next to edges meet the neighbouring face
  const double max_pp = 2.5 * s.spacing() + tolerance;
  const double cos_normal = std::cos(25.0 * M_PI / 180.0);
  std::size_t failed = 0;
  for (std::size_t i = 0; i < p.size(); i += stride) {
    const Eigen::Vector3d q = X * p[i];
    double d = 0;
    const int j = s.Nearest(q, &d);
    const bool ok = d <= max_pp && std::abs(s.normals()[j].dot(q - s.points()[j])) <= tolerance &&
                    s.normals()[j].dot(X.linear() * n[i]) >= cos_normal;
    if (!ok && ++failed > allowed) return false;
  }
  return true;
}

// Principal axes of the sampled surface and the normals of its largest flat regions, deduplicated.
std::vector<Eigen::Vector3d> CandidateAxes(const PartSurface& s) {
  std::vector<Eigen::Vector3d> axes;
  auto add = [&](const Eigen::Vector3d& a) {
    for (const auto& b : axes)
      if (std::abs(a.dot(b)) > std::cos(3.0 * M_PI / 180.0)) return;
    axes.push_back(a.normalized());
  };
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : s.points()) C += (p - s.centroid()) * (p - s.centroid()).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  for (int k = 2; k >= 0; --k) add(eig.eigenvectors().col(k));
  // Normal clusters (greedy, 5°), the ones holding ≥ 2 % of the samples, largest first.
  std::vector<std::pair<Eigen::Vector3d, int>> clusters;
  const double cos5 = std::cos(5.0 * M_PI / 180.0);
  for (const auto& n : s.normals()) {
    bool joined = false;
    for (auto& [c, count] : clusters)
      if (c.dot(n) > cos5) {
        ++count;
        joined = true;
        break;
      }
    if (!joined && clusters.size() < 400) clusters.push_back({n, 1});
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const auto& a, const auto& b) { return a.second > b.second; });
  for (const auto& [c, count] : clusters) {
    if (count < static_cast<int>(s.points().size() / 50) || axes.size() >= 16) break;
    add(c);
  }
  return axes;
}

}  // namespace

FoundSymmetries FindSymmetries(const PartSurface& surface, double diameter, double tolerance) {
  if (tolerance <= 0) tolerance = std::max(0.0005, 0.01 * diameter);
  FoundSymmetries out;
  const Eigen::Vector3d c = surface.centroid();
  const std::vector<Eigen::Vector3d> axes = CandidateAxes(surface);
  for (const Eigen::Vector3d& a : axes) {
    const bool continuous = MapsOntoItself(surface, RotationAbout(a, c, 0.71), tolerance) &&
                            MapsOntoItself(surface, RotationAbout(a, c, 1.93), tolerance) &&
                            MapsOntoItself(surface, RotationAbout(a, c, 2.87), tolerance);
    if (continuous && out.continuous.empty()) {
      out.continuous.push_back({a, c});
      continue;
    }
    for (int order = 12; order >= 2; --order) {
      if (MapsOntoItself(surface, RotationAbout(a, c, 2 * M_PI / order), tolerance)) {
        out.discrete.push_back(RotationAbout(a, c, 2 * M_PI / order));
        break;
      }
    }
  }
  if (!out.continuous.empty()) {
    // Around a continuous axis the discrete part is one flip about a perpendicular axis (more would generate
    // an infinite group); rotations about the continuous axis itself are already covered.
    const Eigen::Vector3d ca = out.continuous.front().axis;
    std::vector<Eigen::Isometry3d> kept;
    for (const auto& X : out.discrete) {
      const Eigen::AngleAxisd aa(X.linear());
      if (std::abs(aa.axis().dot(ca)) < 0.05 && kept.empty()) kept.push_back(X);
    }
    out.discrete = kept;
  }
  return out;
}

namespace {

// Tool-volume test of a TCP frame (z into the part at `o`) against the part's own samples: the cup or the
// fingers, then the body. Returns false with the first intrusion described.
bool ToolClearOfPart(const PartSurface& s, const EndEffectorGeometry& ee, const Eigen::Isometry3d& X_MG,
                     bool vacuum, double jaw_width, std::string* why) {
  const Eigen::Vector3d o = X_MG.translation(), a = X_MG.linear().col(2);
  const Eigen::Vector3d cx = X_MG.linear().col(0), cy = X_MG.linear().col(1);
  const double gap = std::max(0.0015, 1.5 * s.spacing());  // samples at the contact itself are the contact
  const double tool_len = (vacuum ? ee.cup_length : ee.finger_length) + ee.body_length;
  for (const Eigen::Vector3d& q : s.points()) {
    const Eigen::Vector3d e = q - o;
    const double h = -e.dot(a);  // height above the contact, toward the tool
    if (h > tool_len || h < -ee.finger_depth) continue;
    if (vacuum) {
      if (h < gap) continue;
      const double r = (e + h * a).norm();
      const bool in_cup = h < ee.cup_length;
      if (r < (in_cup ? ee.cup_radius : ee.body_radius)) {
        if (why)
          *why = std::string("the ") + (in_cup ? "cup" : "tool body") + " intersects the part (" + Mm(h) +
                 " above the contact, " + Mm(r) + " off its axis)";
        return false;
      }
      continue;
    }
    const double x = e.dot(cx), y = e.dot(cy);
    if (h < ee.finger_length) {
      const double inner = 0.5 * (jaw_width + ee.opening_margin);
      if (std::abs(y) <= ee.finger_depth / 2 && std::abs(x) >= inner && std::abs(x) <= inner + ee.finger_width) {
        if (why) *why = "a finger intersects the part (" + Mm(h) + " above the centre)";
        return false;
      }
    } else if (std::hypot(x, y) < ee.body_radius) {
      if (why) *why = "the tool body intersects the part (" + Mm(h) + " above the centre)";
      return false;
    }
  }
  return true;
}

// The mean normal of the samples near q (zero when none lie within `radius`).
Eigen::Vector3d SurfaceNormalNear(const PartSurface& s, const Eigen::Vector3d& q, double radius) {
  std::vector<int> near;
  s.Within(q, radius, &near);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i : near) sum += s.normals()[i];
  return sum.norm() > 1e-9 ? Eigen::Vector3d(sum.normalized()) : Eigen::Vector3d::Zero();
}

bool ContactOnSurface(const PartSurface& s, const Eigen::Vector3d& p, const Eigen::Vector3d& normal,
                      const char* what, std::string* why) {
  double d = 0;
  s.Nearest(p, &d);
  const double tol = 2.0 * s.spacing() + 0.0005;
  if (d > tol) {
    if (why) *why = std::string("the ") + what + " is " + Mm(d) + " from the part's surface";
    return false;
  }
  const Eigen::Vector3d n = SurfaceNormalNear(s, p, tol);
  if (n.dot(normal) < std::cos(30.0 * M_PI / 180.0)) {
    if (why)
      *why = std::string("the ") + what + "'s normal is " +
             std::to_string(static_cast<int>(std::lround(std::acos(std::clamp(n.dot(normal), -1.0, 1.0)) *
                                                         180.0 / M_PI))) +
             "° off the surface normal there";
    return false;
  }
  return true;
}

// Flat and fully covered under the cup (see the header).
bool FlatPatch(const PartSurface& s, const Eigen::Vector3d& p, const Eigen::Vector3d& n, double radius,
               double flatness, std::vector<int>* scratch) {
  const double band = std::min(0.002, 0.5 * radius);
  const double cos10 = std::cos(10.0 * M_PI / 180.0);
  s.Within(p, radius, scratch);
  for (int i : *scratch) {
    const double h = n.dot(s.points()[i] - p);
    if (std::abs(h) > band) continue;  // another surface (a thin part's far side)
    if (std::abs(h) > flatness || s.normals()[i].dot(n) < cos10) return false;
  }
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  const double reach = 2.0 * s.spacing() + flatness;
  for (const auto& [fraction, count] : {std::pair{0.85, 12}, std::pair{0.45, 6}}) {
    for (int k = 0; k < count; ++k) {
      const double ang = 2 * M_PI * k / count;
      const Eigen::Vector3d q = p + fraction * radius * (std::cos(ang) * u + std::sin(ang) * v);
      double d = 0;
      const int j = s.Nearest(q, &d);
      if (d > reach || s.normals()[j].dot(n) < cos10) return false;
    }
  }
  return true;
}

}  // namespace

bool CheckVacuumGrasp(const PartSurface& surface, const EndEffectorGeometry& ee, const VacuumGrasp& grasp,
                      std::string* why) {
  if (!ContactOnSurface(surface, grasp.point, grasp.normal, "contact point", why)) return false;
  return ToolClearOfPart(surface, ee, TcpFrameWithZ(grasp.point, -grasp.normal, Eigen::Vector3d::UnitX()),
                         true, 0.0, why);
}

bool CheckJawGrasp(const PartSurface& surface, const EndEffectorGeometry& ee, const ParallelJawGrasp& grasp,
                   std::string* why) {
  if (grasp.width + ee.opening_margin > ee.max_opening) {
    if (why)
      *why = "width " + Mm(grasp.width) + " plus the opening margin " + Mm(ee.opening_margin) +
             " exceeds the jaw's stroke " + Mm(ee.max_opening);
    return false;
  }
  for (double side : {1.0, -1.0}) {
    const Eigen::Vector3d contact = grasp.center + side * 0.5 * grasp.width * grasp.closing_axis;
    if (!ContactOnSurface(surface, contact, side * grasp.closing_axis, "jaw contact", why)) return false;
  }
  return ToolClearOfPart(surface, ee, TcpFrameWithZ(grasp.center, grasp.approach, grasp.closing_axis), false,
                         grasp.width, why);
}

std::vector<VacuumGrasp> GenerateVacuumGrasps(const PartSurface& s, const EndEffectorGeometry& ee,
                                              const GraspGenerationOptions& options) {
  const double flatness = options.flatness > 0 ? options.flatness : std::max(0.0003, 0.04 * ee.cup_radius);
  struct Candidate {
    VacuumGrasp grasp;
    double offset;  // of the contact from the line through the centroid along the normal, m
  };
  std::vector<Candidate> candidates;
  std::vector<int> scratch;
  const std::size_t stride = std::max<std::size_t>(1, s.points().size() / 1500);
  for (std::size_t i = 0; i < s.points().size(); i += stride) {
    const Eigen::Vector3d& p = s.points()[i];
    const Eigen::Vector3d& n = s.normals()[i];
    if (!FlatPatch(s, p, n, ee.cup_radius, flatness, &scratch)) continue;
    const Eigen::Vector3d e = p - s.centroid();
    candidates.push_back({{p, n}, (e - e.dot(n) * n).norm()});
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.offset < b.offset; });
  std::vector<VacuumGrasp> out;
  const double cos30 = std::cos(30.0 * M_PI / 180.0);
  for (const Candidate& c : candidates) {
    if (static_cast<int>(out.size()) >= options.max_vacuum) break;
    bool separate = true;
    for (const VacuumGrasp& g : out)
      if (g.normal.dot(c.grasp.normal) > cos30 && (g.point - c.grasp.point).norm() < 2 * ee.cup_radius)
        separate = false;
    if (separate && CheckVacuumGrasp(s, ee, c.grasp)) out.push_back(c.grasp);
  }
  return out;
}

std::vector<ParallelJawGrasp> GenerateJawGrasps(const PartSurface& s, const EndEffectorGeometry& ee,
                                                const GraspGenerationOptions& options) {
  const double max_width = ee.max_opening - ee.opening_margin;
  const double cos15 = std::cos(15.0 * M_PI / 180.0);
  struct Candidate {
    ParallelJawGrasp grasp;
    double offset;  // of the centre from the centroid, m
  };
  std::vector<Candidate> candidates;
  const auto& P = s.points();
  const auto& N = s.normals();
  const double lateral = 1.5 * s.spacing();
  const std::size_t stride = std::max<std::size_t>(1, P.size() / 400);
  for (std::size_t i = 0; i < P.size(); i += stride) {
    // The first surface behind P[i] along its inward normal.
    int first = -1;
    double t_first = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < P.size(); ++j) {
      const Eigen::Vector3d e = P[j] - P[i];
      const double t = -e.dot(N[i]);
      if (t < options.min_opening || t >= t_first || (e + t * N[i]).norm() > lateral) continue;
      first = static_cast<int>(j), t_first = t;
    }
    if (first < 0 || t_first > max_width || N[first].dot(N[i]) > -cos15) continue;
    ParallelJawGrasp g;
    g.closing_axis = N[i];
    g.width = t_first;
    g.center = P[i] - 0.5 * t_first * N[i];
    candidates.push_back({g, (g.center - s.centroid()).norm()});
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.offset < b.offset; });
  std::vector<ParallelJawGrasp> out;
  for (const Candidate& c : candidates) {
    if (static_cast<int>(out.size()) >= options.max_jaw) break;
    bool separate = true;
    for (const ParallelJawGrasp& g : out)
      if (std::abs(g.closing_axis.dot(c.grasp.closing_axis)) > cos15 &&
          (g.center - c.grasp.center).norm() < ee.finger_depth)
        separate = false;
    if (!separate) continue;
    // Approaches perpendicular to the closing axis, every 45°: the clear ones at least 90° apart become
    // grasps (a part lying in a bin offers only some of them to a tool coming from above).
    const Eigen::Vector3d u = c.grasp.closing_axis.unitOrthogonal(), v = c.grasp.closing_axis.cross(u);
    std::vector<Eigen::Vector3d> kept;
    for (int k = 0; k < 8 && static_cast<int>(out.size()) < options.max_jaw; ++k) {
      ParallelJawGrasp g = c.grasp;
      g.approach = std::cos(k * M_PI / 4) * u + std::sin(k * M_PI / 4) * v;
      bool apart = true;
      for (const Eigen::Vector3d& a : kept) apart = apart && a.dot(g.approach) < 0.1;
      if (apart && CheckJawGrasp(s, ee, g)) {
        kept.push_back(g.approach);
        out.push_back(g);
      }
    }
  }
  return out;
}

}  // namespace hcm::perception
