#include "hcm/planning/distance_field.hpp"

#include <dynamicEDT3D/dynamicEDT3D.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>
#include <limits>
#include <stdexcept>

namespace hcm::planning {

bool DistanceFieldOptions::IsValid(std::string* why) const {
  std::string m;
  if (!(resolution > 0.0) || !std::isfinite(resolution))
    m = "resolution must be > 0 m and finite";
  else if (!(max_distance > resolution) || !std::isfinite(max_distance))
    m = "max_distance must be finite and > resolution";
  else if (bounds.isEmpty() || !bounds.min().allFinite() || !bounds.max().allFinite() ||
           ((bounds.max() - bounds.min()).array() < resolution).any())
    m = "bounds must be finite and at least one cell in each direction";
  if (m.empty()) return true;
  if (why) *why = "DistanceFieldOptions." + m;
  return false;
}

struct DistanceField::Impl {
  DistanceFieldOptions options;
  Eigen::Vector3i size;
  std::unique_ptr<DynamicEDT3D> edt;
  std::vector<unsigned char> static_occ, sensed_occ;  // per cell
  std::vector<size_t> sensed_list;                    // the sensed cells' indices, sorted

  explicit Impl(const DistanceFieldOptions& o) : options(o) {
    const Eigen::Vector3d extent = (o.bounds.max() - o.bounds.min()) / o.resolution;
    size = extent.array().ceil().cast<int>().matrix();
    const double cells = static_cast<double>(size.x()) * size.y() * size.z();
    if (cells > 64e6) throw std::invalid_argument("DistanceField: the grid would have more than 64 M cells");
    static_occ.assign(static_cast<size_t>(cells), 0);
    sensed_occ.assign(static_cast<size_t>(cells), 0);
  }
  size_t Index(int x, int y, int z) const { return (static_cast<size_t>(x) * size.y() + y) * size.z() + z; }
  Eigen::Vector3d Centre(int x, int y, int z) const {
    return options.bounds.min() +
           (Eigen::Vector3d(x, y, z) + Eigen::Vector3d::Constant(0.5)) * options.resolution;
  }
  // Cell index range [lo, hi] covering a W box.
  void Range(const Eigen::Vector3d& lo_W, const Eigen::Vector3d& hi_W, Eigen::Vector3i* lo,
             Eigen::Vector3i* hi) const {
    const Eigen::Vector3d a = (lo_W - options.bounds.min()) / options.resolution;
    const Eigen::Vector3d b = (hi_W - options.bounds.min()) / options.resolution;
    for (int i = 0; i < 3; ++i) {
      (*lo)[i] = std::max(0, static_cast<int>(std::floor(a[i])));
      (*hi)[i] = std::min(size[i] - 1, static_cast<int>(std::floor(b[i])));
    }
  }
  void Rebuild() {
    const int maxd = static_cast<int>(std::ceil(options.max_distance / options.resolution));
    edt = std::make_unique<DynamicEDT3D>(maxd * maxd);
    edt->initializeEmpty(size.x(), size.y(), size.z(), true);
    for (int x = 0; x < size.x(); ++x)
      for (int y = 0; y < size.y(); ++y)
        for (int z = 0; z < size.z(); ++z) {
          const size_t i = Index(x, y, z);
          if (static_occ[i] || sensed_occ[i]) edt->occupyCell(x, y, z);
        }
    edt->update(true);
  }
  // Cell-centre distance (m) at integer cell c, clamped into the grid.
  double CellDistance(int x, int y, int z) const {
    x = std::clamp(x, 0, size.x() - 1);
    y = std::clamp(y, 0, size.y() - 1);
    z = std::clamp(z, 0, size.z() - 1);
    const float d = edt->getDistance(x, y, z);
    return std::min(static_cast<double>(d) * options.resolution, options.max_distance);
  }
};

DistanceField::DistanceField(const DistanceFieldOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("DistanceField: " + why);
  impl_ = std::make_unique<Impl>(options);
  impl_->Rebuild();
}
DistanceField::~DistanceField() = default;

const DistanceFieldOptions& DistanceField::options() const { return impl_->options; }
Eigen::Vector3i DistanceField::grid_size() const { return impl_->size; }
int DistanceField::obstacle_cells() const {
  int n = 0;
  for (size_t i = 0; i < impl_->static_occ.size(); ++i) n += impl_->static_occ[i] || impl_->sensed_occ[i];
  return n;
}

FieldUpdate DistanceField::SetStatic(const CollisionWorld& world) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& im = *impl_;
  FieldUpdate u;
  const int before = obstacle_cells();
  std::fill(im.static_occ.begin(), im.static_occ.end(), 0);
  const double half = 0.5 * im.options.resolution;
  for (const Primitive& p : world.primitives()) {
    const double r = p.BoundingRadius() + half;
    Eigen::Vector3i lo, hi;
    im.Range(p.X_WO.translation() - Eigen::Vector3d::Constant(r),
             p.X_WO.translation() + Eigen::Vector3d::Constant(r), &lo, &hi);
    for (int x = lo.x(); x <= hi.x(); ++x)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int z = lo.z(); z <= hi.z(); ++z)
          if (SignedDistance(p, im.Centre(x, y, z), nullptr) <= half) im.static_occ[im.Index(x, y, z)] = 1;
  }
  im.Rebuild();
  const int after = obstacle_cells();
  u.cells_added = std::max(0, after - before);
  u.cells_removed = std::max(0, before - after);
  u.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return u;
}

FieldUpdate DistanceField::SetSensed(const std::vector<OccupiedCell>& cells) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& im = *impl_;
  FieldUpdate u;
  // The grid cells of the new sensed set (sorted, unique), then only the difference to the old set changes.
  std::vector<size_t> next;
  const double half = 0.5 * im.options.resolution;
  for (const OccupiedCell& c : cells) {
    const Eigen::Vector3d e = Eigen::Vector3d::Constant(0.5 * c.size + half);
    Eigen::Vector3i lo, hi;
    im.Range(c.centre_W - e, c.centre_W + e, &lo, &hi);
    for (int x = lo.x(); x <= hi.x(); ++x)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int z = lo.z(); z <= hi.z(); ++z)
          if (((im.Centre(x, y, z) - c.centre_W).cwiseAbs().array() <= e.array()).all())
            next.push_back(im.Index(x, y, z));
  }
  std::sort(next.begin(), next.end());
  next.erase(std::unique(next.begin(), next.end()), next.end());
  std::vector<size_t> added, removed;
  std::set_difference(next.begin(), next.end(), im.sensed_list.begin(), im.sensed_list.end(),
                      std::back_inserter(added));
  std::set_difference(im.sensed_list.begin(), im.sensed_list.end(), next.begin(), next.end(),
                      std::back_inserter(removed));
  const size_t yz = static_cast<size_t>(im.size.y()) * im.size.z();
  auto cell = [&](size_t i) {
    return Eigen::Vector3i(static_cast<int>(i / yz), static_cast<int>((i % yz) / im.size.z()),
                           static_cast<int>(i % im.size.z()));
  };
  for (size_t i : added) {
    im.sensed_occ[i] = 1;
    if (im.static_occ[i]) continue;
    const Eigen::Vector3i c = cell(i);
    im.edt->occupyCell(c.x(), c.y(), c.z());
    ++u.cells_added;
  }
  for (size_t i : removed) {
    im.sensed_occ[i] = 0;
    if (im.static_occ[i]) continue;
    const Eigen::Vector3i c = cell(i);
    im.edt->clearCell(c.x(), c.y(), c.z());
    ++u.cells_removed;
  }
  im.sensed_list.swap(next);
  if (u.cells_added || u.cells_removed) im.edt->update(true);
  u.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return u;
}

double DistanceField::Distance(const Eigen::Vector3d& p_W, Eigen::Vector3d* gradient_W) const {
  const Impl& im = *impl_;
  if (!im.options.bounds.contains(p_W)) {
    if (gradient_W) gradient_W->setZero();
    return im.options.max_distance;
  }
  const double res = im.options.resolution;
  // Trilinear interpolation between the 8 surrounding cell centres.
  const Eigen::Vector3d g = (p_W - im.options.bounds.min()) / res - Eigen::Vector3d::Constant(0.5);
  const Eigen::Vector3i c = g.array().floor().cast<int>().matrix();
  const Eigen::Vector3d f = g - c.cast<double>();
  double v[2][2][2];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) v[i][j][k] = im.CellDistance(c.x() + i, c.y() + j, c.z() + k);
  double d = 0.0;
  Eigen::Vector3d grad = Eigen::Vector3d::Zero();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) {
        const double wx = i ? f.x() : 1.0 - f.x(), wy = j ? f.y() : 1.0 - f.y(), wz = k ? f.z() : 1.0 - f.z();
        d += wx * wy * wz * v[i][j][k];
        grad.x() += (i ? 1.0 : -1.0) * wy * wz * v[i][j][k];
        grad.y() += (j ? 1.0 : -1.0) * wx * wz * v[i][j][k];
        grad.z() += (k ? 1.0 : -1.0) * wx * wy * v[i][j][k];
      }
  const double out = d - 0.5 * res;
  if (gradient_W) *gradient_W = out > 0.0 ? Eigen::Vector3d(grad / res) : Eigen::Vector3d::Zero();
  return std::max(0.0, out);
}

SphereFieldClearance FieldClearance(const DistanceField& field, const SphereChecker& checker,
                                    const Eigen::Ref<const Eigen::VectorXd>& q) {
  checker.PlaceAll(q);
  SphereFieldClearance out;
  out.clearance = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_gradient = Eigen::Vector3d::Zero(), g;
  for (int i = 0; i < checker.num_spheres(); ++i) {
    const double c = field.Distance(checker.SphereCentre(i), &g) - checker.sphere_radius(i);
    if (c < out.clearance) {
      out.clearance = c;
      out.sphere = i;
      best_gradient = g;
    }
  }
  out.gradient = Eigen::VectorXd::Zero(checker.dof());
  if (out.sphere >= 0) {
    Contact contact;
    contact.a = out.sphere;
    contact.normal_W = best_gradient;  // d distance / d centre (not normalised: the interpolant's gradient)
    checker.ContactGradient(contact, out.gradient);
  }
  return out;
}

}  // namespace hcm::planning
