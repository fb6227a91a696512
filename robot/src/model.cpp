#include "hcm/robot/model.hpp"

#include <tinyxml2.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "hcm/geometry/mesh_io.hpp"
#include "hcm/robot/resource.hpp"

namespace hcm::robot {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void Fail(ModelErrorCode code, const std::string& source, const std::string& what) {
  throw RobotModelError(code, "robot model '" + source + "': " + what);
}

Eigen::Isometry3d XyzRpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  X.translation() = xyz;
  return X;
}

Eigen::Isometry3d FromUrdfPose(const urdf::Pose& pose) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return X;
}

Eigen::Vector3d ParseTriple(const char* text, const Eigen::Vector3d& fallback) {
  if (text == nullptr) return fallback;
  std::istringstream in(text);
  Eigen::Vector3d v;
  if (!(in >> v.x() >> v.y() >> v.z())) return fallback;
  return v;
}

Eigen::Isometry3d ParseOrigin(const tinyxml2::XMLElement* parent) {
  const tinyxml2::XMLElement* origin = parent->FirstChildElement("origin");
  if (origin == nullptr) return Eigen::Isometry3d::Identity();
  return XyzRpy(ParseTriple(origin->Attribute("xyz"), Eigen::Vector3d::Zero()),
                ParseTriple(origin->Attribute("rpy"), Eigen::Vector3d::Zero()));
}

// Rotation taking the z axis onto `axis` (unit).
Eigen::Matrix3d RotationZTo(const Eigen::Vector3d& axis) {
  if ((axis - Eigen::Vector3d::UnitZ()).norm() < 1e-12) return Eigen::Matrix3d::Identity();
  if ((axis + Eigen::Vector3d::UnitZ()).norm() < 1e-12) {
    return Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  }
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
}

struct XmlJoint {
  std::string name, type, parent, child;
};

struct XmlScan {
  std::vector<std::string> links;  // document order
  std::map<std::string, std::vector<CollisionShape>> collision;
  std::map<std::string, std::vector<Sphere>> mesh_spheres;  // per link: the covers of its meshes (link frame)
  std::vector<XmlJoint> joints;
  std::string stripped_xml;  // the document without <collision> elements (urdfdom knows no capsules)
};

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "'" : ", '") + item + "'";
  return out;
}

CollisionShape ParseShape(const tinyxml2::XMLElement* collision, const std::string& link,
                          const std::string& source) {
  CollisionShape shape;
  shape.X_link_shape = ParseOrigin(collision);
  const tinyxml2::XMLElement* geometry = collision->FirstChildElement("geometry");
  const tinyxml2::XMLElement* g = geometry ? geometry->FirstChildElement() : nullptr;
  if (g == nullptr)
    Fail(ModelErrorCode::kParseError, source, "link '" + link + "': <collision> without geometry");
  const std::string kind = g->Name();
  if (kind == "sphere") {
    shape.type = ShapeType::kSphere;
    shape.radius = g->DoubleAttribute("radius", -1.0);
  } else if (kind == "box") {
    shape.type = ShapeType::kBox;
    shape.box_size = ParseTriple(g->Attribute("size"), Eigen::Vector3d::Constant(-1.0));
  } else if (kind == "cylinder" || kind == "capsule") {
    shape.type = kind == "cylinder" ? ShapeType::kCylinder : ShapeType::kCapsule;
    shape.radius = g->DoubleAttribute("radius", -1.0);
    shape.length = g->DoubleAttribute("length", -1.0);
  } else if (kind == "mesh") {
    shape.type = ShapeType::kMesh;
    shape.mesh_filename = g->Attribute("filename") ? g->Attribute("filename") : "";
    if (shape.mesh_filename.empty()) {
      Fail(ModelErrorCode::kMeshError, source, "link '" + link + "': collision <mesh> without a filename");
    }
    shape.mesh_scale = ParseTriple(g->Attribute("scale"), Eigen::Vector3d::Constant(NAN));
    if (g->Attribute("scale") == nullptr) shape.mesh_scale = Eigen::Vector3d::Ones();
    if (!shape.mesh_scale.allFinite() || (shape.mesh_scale.array() == 0.0).any()) {
      Fail(ModelErrorCode::kMeshError, source,
           "link '" + link + "': collision mesh '" + shape.mesh_filename + "': scale '" +
               (g->Attribute("scale") ? g->Attribute("scale") : "") +
               "' must be three finite non-zero numbers");
    }
    return shape;
  } else {
    Fail(ModelErrorCode::kParseError, source,
         "link '" + link + "': unknown collision geometry <" + kind + ">");
  }
  const bool bad = (shape.type == ShapeType::kBox)
                       ? (shape.box_size.minCoeff() <= 0.0)
                       : (shape.radius <= 0.0 || (shape.type != ShapeType::kSphere && shape.length < 0.0));
  if (bad) {
    Fail(ModelErrorCode::kParseError, source,
         "link '" + link + "': collision <" + kind + "> needs positive dimensions");
  }
  return shape;
}

XmlScan ScanXml(const std::string& xml, const std::string& source) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    Fail(ModelErrorCode::kParseError, source, std::string("not well-formed XML: ") + doc.ErrorStr());
  }
  tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) Fail(ModelErrorCode::kParseError, source, "no <robot> element");
  XmlScan scan;
  for (tinyxml2::XMLElement* link = robot->FirstChildElement("link"); link;
       link = link->NextSiblingElement("link")) {
    const char* name = link->Attribute("name");
    if (name == nullptr) Fail(ModelErrorCode::kParseError, source, "a <link> without a name");
    scan.links.push_back(name);
    std::vector<CollisionShape>& shapes = scan.collision[name];
    std::vector<tinyxml2::XMLElement*> to_delete;
    for (tinyxml2::XMLElement* c = link->FirstChildElement("collision"); c;
         c = c->NextSiblingElement("collision")) {
      shapes.push_back(ParseShape(c, name, source));
      to_delete.push_back(c);
    }
    for (tinyxml2::XMLElement* c : to_delete) link->DeleteChild(c);
  }
  static const std::set<std::string> kKnownTypes = {"revolute", "continuous", "prismatic",
                                                    "fixed",    "floating",   "planar"};
  for (const tinyxml2::XMLElement* j = robot->FirstChildElement("joint"); j;
       j = j->NextSiblingElement("joint")) {
    XmlJoint joint;
    joint.name = j->Attribute("name") ? j->Attribute("name") : "";
    joint.type = j->Attribute("type") ? j->Attribute("type") : "";
    const tinyxml2::XMLElement* parent = j->FirstChildElement("parent");
    const tinyxml2::XMLElement* child = j->FirstChildElement("child");
    joint.parent = parent && parent->Attribute("link") ? parent->Attribute("link") : "";
    joint.child = child && child->Attribute("link") ? child->Attribute("link") : "";
    if (!kKnownTypes.count(joint.type)) {
      Fail(ModelErrorCode::kUnknownJointType, source,
           "joint '" + joint.name + "' has unknown type '" + joint.type +
               "' (supported: revolute, continuous, prismatic, fixed)");
    }
    scan.joints.push_back(joint);
  }
  // Structure: every joint names existing links; every link has at most one parent; exactly one root.
  std::set<std::string> link_set(scan.links.begin(), scan.links.end());
  std::map<std::string, std::string> parent_joint_of;
  for (const XmlJoint& joint : scan.joints) {
    for (const std::string* end : {&joint.parent, &joint.child}) {
      if (!link_set.count(*end)) {
        Fail(ModelErrorCode::kParseError, source,
             "joint '" + joint.name + "' names unknown link '" + *end + "'");
      }
    }
    auto [it, inserted] = parent_joint_of.emplace(joint.child, joint.name);
    if (!inserted) {
      Fail(ModelErrorCode::kKinematicLoop, source,
           "kinematic loop: link '" + joint.child + "' is the child of both joint '" + it->second +
               "' and joint '" + joint.name + "'");
    }
  }
  std::vector<std::string> roots;
  for (const std::string& link : scan.links) {
    if (!parent_joint_of.count(link)) roots.push_back(link);
  }
  if (roots.empty()) {
    Fail(ModelErrorCode::kKinematicLoop, source,
         "kinematic loop: every link has a parent joint, so there is no root (loop through link '" +
             scan.links.front() + "')");
  }
  if (roots.size() > 1) {
    Fail(ModelErrorCode::kParseError, source,
         "more than one root link: " + Join(roots) + " (the URDF is not a tree)");
  }
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  scan.stripped_xml = printer.CStr();
  return scan;
}

// A mesh file read and scaled once per (file, scale), with its sphere cover.
struct LoadedMesh {
  std::shared_ptr<const geometry::TriangleMesh> mesh;
  SphereCover cover;
};

LoadedMesh ReadScaledMesh(const std::string& path, const Eigen::Vector3d& scale,
                          const SphereCoverOptions& cover) {
  geometry::TriangleMesh mesh = geometry::ReadMesh(path);
  std::vector<Eigen::Vector3d> vertices = mesh.vertices();
  for (Eigen::Vector3d& v : vertices) v = v.cwiseProduct(scale);
  geometry::TriangleMesh scaled(std::move(vertices), mesh.faces());
  if (scale.prod() < 0.0) scaled.FlipFaces();  // a mirroring scale turns the faces inside out
  LoadedMesh out;
  out.cover = CoverMeshWithSpheres(scaled, cover);
  out.mesh = std::make_shared<const geometry::TriangleMesh>(std::move(scaled));
  return out;
}

// Resolves, reads and covers every collision mesh of the scan (kMeshError names the link and the file).
void LoadCollisionMeshes(XmlScan& scan, const std::string& source, const ResourceSearch& search,
                         const LoadOptions& options) {
  for (const auto& entry : options.link_sphere_cover) {
    if (std::find(scan.links.begin(), scan.links.end(), entry.first) == scan.links.end()) {
      Fail(ModelErrorCode::kInvalidOptions, source,
           "LoadOptions.link_sphere_cover names link '" + entry.first + "', which the URDF does not have");
    }
  }
  // Keyed by file, scale and cover excess: a file shared by several links is read and covered once.
  std::map<std::pair<std::string, std::array<double, 5>>, LoadedMesh> loaded;
  for (const std::string& link : scan.links) {  // document order: the first bad mesh in the file is named
    const auto custom = options.link_sphere_cover.find(link);
    const SphereCoverOptions& cover =
        custom == options.link_sphere_cover.end() ? options.sphere_cover : custom->second;
    for (CollisionShape& shape : scan.collision[link]) {
      if (shape.type != ShapeType::kMesh) continue;
      const std::string where = "link '" + link + "': collision mesh '" + shape.mesh_filename + "': ";
      try {
        shape.mesh_path = ResolveResource(shape.mesh_filename, search);
        const auto key =
            std::make_pair(shape.mesh_path, std::array<double, 5>{shape.mesh_scale.x(), shape.mesh_scale.y(),
                                                                  shape.mesh_scale.z(), cover.max_excess,
                                                                  cover.interior_spacing});
        auto it = loaded.find(key);
        if (it == loaded.end())
          it = loaded.emplace(key, ReadScaledMesh(shape.mesh_path, shape.mesh_scale, cover)).first;
        shape.mesh = it->second.mesh;
        shape.mesh_cover = it->second.cover.stats;
        for (const Sphere& s : it->second.cover.spheres)
          scan.mesh_spheres[link].push_back({shape.X_link_shape * s.centre_in_link, s.radius});
      } catch (const ResourceError& e) {  // its message starts with the quoted reference
        Fail(ModelErrorCode::kMeshError, source, "link '" + link + "': collision mesh " + e.what());
      } catch (const geometry::MeshIoError& e) {
        Fail(ModelErrorCode::kMeshError, source, where + "cannot be read: " + e.what());
      } catch (const std::invalid_argument& e) {
        Fail(ModelErrorCode::kMeshError, source, where + e.what());
      }
    }
  }
}

Inertia FromUrdfInertial(const urdf::Inertial& inertial) {
  Inertia inertia;
  inertia.mass = inertial.mass;
  const Eigen::Isometry3d X_link_com = FromUrdfPose(inertial.origin);
  Eigen::Matrix3d I;
  I << inertial.ixx, inertial.ixy, inertial.ixz, inertial.ixy, inertial.iyy, inertial.iyz, inertial.ixz,
      inertial.iyz, inertial.izz;
  inertia.com = X_link_com.translation();
  inertia.inertia_about_com = X_link_com.linear() * I * X_link_com.linear().transpose();
  return inertia;
}

double YamlNumber(const YAML::Node& node, const std::string& key, double fallback, const std::string& where) {
  if (!node[key]) return fallback;
  try {
    return node[key].as<double>();
  } catch (const YAML::Exception&) {
    throw RobotModelError(ModelErrorCode::kInvalidLimits, where + ": '" + key + "' must be a number");
  }
}

}  // namespace

double JointFriction::Torque(double joint_velocity) const {
  double coulomb = 0.0;
  if (phi1 != 0.0) {
    coulomb =
        phi1 / (1.0 + std::exp(-phi2 * (joint_velocity + phi3))) - phi1 / (1.0 + std::exp(-phi2 * phi3));
  }
  return coulomb + viscous * joint_velocity;
}

Inertia Inertia::Transformed(const Eigen::Isometry3d& X_GF) const {
  Inertia out;
  out.mass = mass;
  out.com = X_GF * com;
  out.inertia_about_com = X_GF.linear() * inertia_about_com * X_GF.linear().transpose();
  return out;
}

Inertia Inertia::operator+(const Inertia& other) const {
  Inertia out;
  out.mass = mass + other.mass;
  if (out.mass <= 0.0) return out;
  out.com = (mass * com + other.mass * other.com) / out.mass;
  auto shifted = [&](const Inertia& body) {
    const Eigen::Vector3d d = body.com - out.com;
    return Eigen::Matrix3d(body.inertia_about_com +
                           body.mass * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose()));
  };
  out.inertia_about_com = shifted(*this) + shifted(other);
  return out;
}

Eigen::Matrix3d Inertia::InertiaAboutOrigin() const {
  return inertia_about_com + mass * (com.squaredNorm() * Eigen::Matrix3d::Identity() - com * com.transpose());
}

bool Inertia::IsPhysical(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (!(mass > 0.0) || !std::isfinite(mass)) {
    std::ostringstream s;
    s << "mass must be > 0 kg (got " << mass << ")";
    return fail(s.str());
  }
  if (!inertia_about_com.allFinite() || !com.allFinite())
    return fail("inertia or centre of mass is not finite");
  if ((inertia_about_com - inertia_about_com.transpose()).norm() > 1e-12 * (1.0 + inertia_about_com.norm())) {
    return fail("inertia tensor is not symmetric");
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(inertia_about_com);
  const Eigen::Vector3d l = eig.eigenvalues();  // ascending
  const double tolerance = 1e-9 * std::max(l.cwiseAbs().maxCoeff(), 1e-12);
  if (l(0) <= 0.0) {
    std::ostringstream s;
    s << "inertia tensor is not positive definite (principal moments " << l(0) << ", " << l(1) << ", " << l(2)
      << " kg m^2)";
    return fail(s.str());
  }
  if (l(0) + l(1) < l(2) - tolerance) {
    std::ostringstream s;
    s << "principal moments " << l(0) << ", " << l(1) << ", " << l(2)
      << " kg m^2 violate the triangle inequality (" << l(0) << " + " << l(1) << " < " << l(2) << ")";
    return fail(s.str());
  }
  return true;
}

SpatialInertia SpatialInertia::From(const Inertia& inertia) {
  SpatialInertia out;
  out.mass = inertia.mass;
  out.first_moment = inertia.mass * inertia.com;
  out.about_origin = inertia.InertiaAboutOrigin();
  return out;
}

bool Payload::IsValid(std::string* why) const {
  if (!(mass >= 0.0) || !std::isfinite(mass)) {
    if (why) *why = "payload mass must be >= 0 kg";
    return false;
  }
  if (mass == 0.0) return true;
  if (inertia_about_com.isZero(0.0) && com_in_tcp.allFinite()) return true;  // a point mass
  Inertia inertia{mass, com_in_tcp, inertia_about_com};
  std::string reason;
  if (!inertia.IsPhysical(&reason)) {
    if (why) *why = "payload: " + reason;
    return false;
  }
  return true;
}

bool IsMovable(const urdf::Joint& joint) {
  return joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::CONTINUOUS ||
         joint.type == urdf::Joint::PRISMATIC;
}

// The default tip: the leaf with the most movable joints above it (ties by name).
std::string DeepestLeaf(const urdf::LinkConstSharedPtr& root) {
  std::string tip;
  int best_depth = -1;
  std::function<void(const urdf::LinkConstSharedPtr&, int)> visit = [&](const urdf::LinkConstSharedPtr& link,
                                                                        int depth) {
    if (link->child_links.empty() && (depth > best_depth || (depth == best_depth && link->name < tip))) {
      best_depth = depth;
      tip = link->name;
    }
    for (const auto& child : link->child_links)
      visit(child, depth + (IsMovable(*child->parent_joint) ? 1 : 0));
  };
  visit(root, 0);
  return tip;
}

// Builds a RobotModel from the scanned XML, urdfdom's model and the limits YAML, in stages: the chain from
// the root to the tip, a walk of the link tree that welds links to bodies (one per movable chain joint), the
// bodies' inertias, then the limits YAML and the tool offset.
class ModelBuilder {
 public:
  static RobotModel Build(const std::string& xml, const std::string& source, const std::string& yaml_path,
                          const LoadOptions& options, const std::string& base_directory) {
    XmlScan scan = ScanXml(xml, source);
    LoadCollisionMeshes(
        scan, source, {base_directory, options.package_path, options.use_package_path_environment}, options);
    urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDF(scan.stripped_xml);
    if (!urdf)
      Fail(ModelErrorCode::kParseError, source, "urdfdom could not parse the URDF (see its log above)");

    ModelBuilder builder(scan, source, options);
    RobotModel& model = builder.model_;
    model.name_ = urdf->getName();
    model.source_ = source;
    model.gravity_ = options.gravity;
    const urdf::LinkConstSharedPtr root = urdf->getRoot();
    const std::string tip = options.tip_link.empty() ? DeepestLeaf(root) : options.tip_link;
    builder.ReadChain(*urdf, tip);
    builder.X_body_link_[root->name] = Eigen::Isometry3d::Identity();
    builder.Walk(root, -1);
    if (model.bodies_.empty()) {
      Fail(ModelErrorCode::kParseError, source,
           "the chain from '" + root->name + "' to '" + tip + "' has no movable joint");
    }
    builder.SumBodyInertias();
    model.tip_link_ = builder.link_index_.at(tip);
    if (model.links_[model.tip_link_].body != static_cast<int>(model.bodies_.size()) - 1) {
      Fail(ModelErrorCode::kParseError, source, "internal: tip link is not on the last body");
    }

    if (!yaml_path.empty()) ReadYaml(model, yaml_path);
    if (options.has_tool_offset) model.X_tip_tcp_ = options.X_tip_tcp;
    model.X_body_tcp_ = model.links_[model.tip_link_].X_body_link * model.X_tip_tcp_;
    return std::move(builder.model_);
  }

 private:
  ModelBuilder(const XmlScan& scan, const std::string& source, const LoadOptions& options)
      : scan_(scan), source_(source), options_(options) {}

  // The joints from the root to `tip`; a planar or floating one on it is refused.
  void ReadChain(const urdf::ModelInterface& urdf, const std::string& tip) {
    urdf::LinkConstSharedPtr tip_link = urdf.getLink(tip);
    if (!tip_link) {
      Fail(ModelErrorCode::kUnknownLink, source_, "tip link '" + tip + "' is not a link of the URDF");
    }
    for (urdf::LinkConstSharedPtr link = tip_link; link->getParent(); link = link->getParent()) {
      const urdf::JointConstSharedPtr& joint = link->parent_joint;
      chain_joints_.insert(joint->name);
      if (joint->type == urdf::Joint::PLANAR || joint->type == urdf::Joint::FLOATING) {
        Fail(ModelErrorCode::kUnknownJointType, source_,
             "joint '" + joint->name + "' is " +
                 (joint->type == urdf::Joint::PLANAR ? "planar" : "floating") +
                 ", which is not supported on the chain (supported: revolute, continuous, prismatic, fixed)");
      }
    }
  }

  // Adds `link` (welded to `body`, -1 for the fixed base) and, depth first, everything below it.
  void Walk(const urdf::LinkConstSharedPtr& link, int body) {
    link_index_[link->name] = static_cast<int>(model_.links_.size());
    model_.links_.push_back(MakeLinkFrame(*link, body));
    ReadInertial(*link);
    for (const auto& child : link->child_links) {
      const urdf::Joint& joint = *child->parent_joint;
      const Eigen::Isometry3d X_link_joint = FromUrdfPose(joint.parent_to_joint_origin_transform);
      if (IsMovable(joint) && chain_joints_.count(joint.name)) {
        Walk(child, AddBody(joint, *link, *child, X_link_joint));
      } else {
        if (IsMovable(joint)) model_.locked_joints_.push_back(joint.name);
        X_body_link_[child->name] = X_body_link_.at(link->name) * X_link_joint;
        Walk(child, body);
      }
    }
  }

  LinkFrame MakeLinkFrame(const urdf::Link& link, int body) const {
    LinkFrame frame;
    frame.name = link.name;
    frame.body = body;
    frame.X_body_link = X_body_link_.at(link.name);
    frame.collision =
        scan_.collision.count(link.name) ? scan_.collision.at(link.name) : std::vector<CollisionShape>{};
    for (const CollisionShape& shape : frame.collision) {
      if (shape.type == ShapeType::kMesh) continue;  // covered once per file in LoadCollisionMeshes
      for (const Sphere& s : SpheresCovering(shape)) frame.spheres.push_back(s);
    }
    if (scan_.mesh_spheres.count(link.name)) {
      const std::vector<Sphere>& cover = scan_.mesh_spheres.at(link.name);
      frame.spheres.insert(frame.spheres.end(), cover.begin(), cover.end());
    }
    return frame;
  }

  void ReadInertial(const urdf::Link& link) {
    if (!link.inertial) return;
    if (link.inertial->mass == 0.0 && options_.allow_zero_mass_links) return;  // a massless frame
    Inertia inertia = FromUrdfInertial(*link.inertial);
    std::string why;
    if (!inertia.IsPhysical(&why)) {
      const std::string hint =
          link.inertial->mass == 0.0
              ? " (set LoadOptions::allow_zero_mass_links to treat it as a massless frame)"
              : "";
      Fail(ModelErrorCode::kNonPhysicalInertial, source_,
           "link '" + link.name + "': non-physical inertial: " + why + hint);
    }
    link_inertia_[link.name] = inertia;
  }

  // A movable chain joint starts a body (its z axis along the joint axis); returns the body's index.
  int AddBody(const urdf::Joint& joint, const urdf::Link& parent, const urdf::Link& child,
              const Eigen::Isometry3d& X_link_joint) {
    Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
    if (axis.norm() < 1e-9)
      Fail(ModelErrorCode::kParseError, source_, "joint '" + joint.name + "' has a zero axis");
    axis.normalize();
    Body new_body;
    new_body.X_link_body = Eigen::Isometry3d::Identity();
    new_body.X_link_body.linear() = RotationZTo(axis);
    new_body.X_parent_body0 = X_body_link_.at(parent.name) * X_link_joint * new_body.X_link_body;
    const int index = static_cast<int>(model_.bodies_.size());
    model_.bodies_.push_back(new_body);
    body_first_link_.push_back(child.name);
    model_.joints_.push_back(MakeJoint(joint, parent, child));
    X_body_link_[child.name] = new_body.X_link_body.inverse();
    return index;
  }

  Joint MakeJoint(const urdf::Joint& joint, const urdf::Link& parent, const urdf::Link& child) const {
    Joint info;
    info.name = joint.name;
    info.type = joint.type == urdf::Joint::PRISMATIC    ? JointType::kPrismatic
                : joint.type == urdf::Joint::CONTINUOUS ? JointType::kContinuous
                                                        : JointType::kRevolute;
    info.parent_link = parent.name;
    info.child_link = child.name;
    if (info.type != JointType::kContinuous) {
      if (!joint.limits)
        Fail(ModelErrorCode::kInvalidLimits, source_, "joint '" + joint.name + "' has no <limit>");
      info.limits.position_min = joint.limits->lower;
      info.limits.position_max = joint.limits->upper;
      if (info.limits.position_min > info.limits.position_max) {
        Fail(ModelErrorCode::kInvalidLimits, source_,
             "joint '" + joint.name + "': lower limit is above the upper limit");
      }
    }
    if (joint.limits) {
      if (joint.limits->velocity > 0.0) info.limits.velocity = joint.limits->velocity;
      if (joint.limits->effort > 0.0) info.limits.effort = joint.limits->effort;
    }
    return info;
  }

  // Each body's inertia: the sum of every link welded to it. A body with none moves no mass: refused.
  void SumBodyInertias() {
    std::vector<Inertia> sum(model_.bodies_.size());
    std::vector<bool> has_mass(model_.bodies_.size(), false);
    for (const LinkFrame& frame : model_.links_) {
      if (frame.body < 0 || !link_inertia_.count(frame.name)) continue;
      const Inertia in_body = link_inertia_.at(frame.name).Transformed(frame.X_body_link);
      sum[frame.body] = has_mass[frame.body] ? sum[frame.body] + in_body : in_body;
      has_mass[frame.body] = true;
    }
    for (size_t i = 0; i < model_.bodies_.size(); ++i) {
      if (!has_mass[i]) {
        Fail(ModelErrorCode::kMissingInertial, source_,
             "joint '" + model_.joints_[i].name + "' moves no mass: link '" + body_first_link_[i] +
                 "' and the links welded to it have no <inertial>");
      }
      Body& body = model_.bodies_[i];
      body.link = link_index_.at(body_first_link_[i]);
      body.inertia = sum[i];
      body.spatial = SpatialInertia::From(sum[i]);
    }
  }

  const XmlScan& scan_;
  const std::string& source_;
  const LoadOptions& options_;
  RobotModel model_;
  std::set<std::string> chain_joints_;
  std::map<std::string, int> link_index_;
  std::map<std::string, Eigen::Isometry3d> X_body_link_;  // per link, in its body's frame
  std::map<std::string, Inertia> link_inertia_;
  std::vector<std::string> body_first_link_;

 public:
  static void ReadYaml(RobotModel& model, const std::string& path) {
    const std::string where = "limits YAML '" + path + "'";
    YAML::Node root;
    try {
      root = YAML::LoadFile(path);
    } catch (const YAML::Exception& e) {
      throw RobotModelError(ModelErrorCode::kInvalidLimits, where + ": " + e.what());
    }
    if (const YAML::Node joints = root["joints"]) {
      if (!joints.IsMap())
        throw RobotModelError(ModelErrorCode::kInvalidLimits, where + ": 'joints' must be a map");
      for (const auto& entry : joints) {
        const std::string name = entry.first.as<std::string>();
        const int index = model.FindJoint(name);
        if (index < 0) {
          throw RobotModelError(ModelErrorCode::kInvalidLimits,
                                where + ": joint '" + name + "' is not a movable joint of the chain");
        }
        Joint& joint = model.joints_[index];
        const YAML::Node& node = entry.second;
        const std::string at = where + ", joint '" + name + "'";
        joint.limits.acceleration = YamlNumber(node, "acceleration", joint.limits.acceleration, at);
        joint.limits.jerk = YamlNumber(node, "jerk", joint.limits.jerk, at);
        joint.limits.effort_rate = YamlNumber(node, "torque_rate", joint.limits.effort_rate, at);
        joint.armature = YamlNumber(node, "armature", joint.armature, at);
        if (node["friction"]) {
          const YAML::Node f = node["friction"];
          joint.friction.phi1 = YamlNumber(f, "phi1", 0.0, at);
          joint.friction.phi2 = YamlNumber(f, "phi2", 0.0, at);
          joint.friction.phi3 = YamlNumber(f, "phi3", 0.0, at);
          joint.friction.viscous = YamlNumber(f, "viscous", 0.0, at);
        }
        for (double value : {joint.limits.acceleration, joint.limits.jerk, joint.limits.effort_rate}) {
          if (!(value > 0.0))
            throw RobotModelError(ModelErrorCode::kInvalidLimits, at + ": limits must be > 0");
        }
        if (!(joint.armature >= 0.0)) {
          throw RobotModelError(ModelErrorCode::kInvalidLimits, at + ": armature must be >= 0");
        }
      }
    }
    if (const YAML::Node tool = root["tool"]) {
      auto triple = [&](const char* key) {
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        if (tool[key]) {
          if (!tool[key].IsSequence() || tool[key].size() != 3) {
            throw RobotModelError(ModelErrorCode::kInvalidLimits,
                                  where + ": tool." + key + " must be [x, y, z]");
          }
          for (int k = 0; k < 3; ++k) v(k) = tool[key][k].as<double>();
        }
        return v;
      };
      model.X_tip_tcp_ = XyzRpy(triple("xyz"), triple("rpy"));
    }
    if (const YAML::Node ik = root["analytic_ik"]) {
      model.analytic_ik_.type = ik["type"] ? ik["type"].as<std::string>() : "";
      for (const auto& entry : ik) {
        const std::string key = entry.first.as<std::string>();
        if (key == "type") continue;
        model.analytic_ik_.values[key] = YamlNumber(ik, key, 0.0, where + ", analytic_ik");
      }
    }
  }
};

bool LoadOptions::IsValid(std::string* why) const {
  const std::string m = [&]() -> std::string {
    std::string reason;
    const Eigen::Matrix3d R = X_tip_tcp.linear();
    if (!gravity.allFinite()) return "gravity must be finite";
    if (has_tool_offset &&
        (!X_tip_tcp.matrix().allFinite() ||
         !(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-9) || R.determinant() < 0.0)) {
      return "X_tip_tcp must be a finite rigid transform (a rotation and a translation)";
    }
    if (!sphere_cover.IsValid(&reason)) return "sphere_cover: " + reason;
    for (const auto& [link, cover] : link_sphere_cover)
      if (!cover.IsValid(&reason)) return "link_sphere_cover['" + link + "']: " + reason;
    if (!base_directory.empty() && !fs::is_directory(base_directory))
      return "base_directory '" + base_directory + "' is not a directory";
    for (const std::string& d : package_path)
      if (d.empty() || !fs::is_directory(d)) return "package_path entry '" + d + "' is not a directory";
    return "";
  }();
  if (m.empty()) return true;
  if (why) *why = "LoadOptions." + m;
  return false;
}

namespace {
void CheckOptions(const LoadOptions& options, const std::string& source) {
  std::string why;
  if (!options.IsValid(&why)) Fail(ModelErrorCode::kInvalidOptions, source, why);
}
}  // namespace

RobotModel RobotModel::FromUrdfFile(const std::string& path, const LoadOptions& options) {
  CheckOptions(options, path);
  std::ifstream in(path);
  if (!fs::is_regular_file(path) || !in) {
    throw RobotModelError(ModelErrorCode::kFileNotFound, "robot model: URDF file '" + path + "' not found");
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string yaml = options.limits_yaml;
  if (yaml.empty()) {
    fs::path candidate = fs::path(path);
    candidate.replace_extension(".limits.yaml");
    if (fs::exists(candidate)) yaml = candidate.string();
  } else if (!fs::exists(yaml)) {
    throw RobotModelError(ModelErrorCode::kFileNotFound, "robot model: limits YAML '" + yaml + "' not found");
  }
  const std::string base =
      options.base_directory.empty() ? fs::absolute(path).parent_path().string() : options.base_directory;
  return ModelBuilder::Build(buffer.str(), path, yaml, options, base);
}

RobotModel RobotModel::FromUrdfString(const std::string& urdf_xml, const LoadOptions& options) {
  CheckOptions(options, "<string>");
  if (!options.limits_yaml.empty() && !fs::exists(options.limits_yaml)) {
    throw RobotModelError(ModelErrorCode::kFileNotFound,
                          "robot model: limits YAML '" + options.limits_yaml + "' not found");
  }
  return ModelBuilder::Build(urdf_xml, "<string>", options.limits_yaml, options, options.base_directory);
}

int RobotModel::FindLink(std::string_view link_name) const {
  for (size_t i = 0; i < links_.size(); ++i) {
    if (links_[i].name == link_name) return static_cast<int>(i);
  }
  return -1;
}

int RobotModel::FindJoint(std::string_view joint_name) const {
  for (size_t i = 0; i < joints_.size(); ++i) {
    if (joints_[i].name == joint_name) return static_cast<int>(i);
  }
  return -1;
}

Inertia RobotModel::BodyInertiaInLinkFrame(int body) const {
  return bodies_.at(body).inertia.Transformed(bodies_.at(body).X_link_body);
}

Eigen::VectorXd RobotModel::PositionMin() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v(i) = joints_[i].limits.position_min;
  return v;
}
Eigen::VectorXd RobotModel::PositionMax() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v(i) = joints_[i].limits.position_max;
  return v;
}
Eigen::VectorXd RobotModel::VelocityLimits() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v(i) = joints_[i].limits.velocity;
  return v;
}
Eigen::VectorXd RobotModel::EffortLimits() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v(i) = joints_[i].limits.effort;
  return v;
}
Eigen::VectorXd RobotModel::Armature() const {
  Eigen::VectorXd v(dof());
  for (int i = 0; i < dof(); ++i) v(i) = joints_[i].armature;
  return v;
}

bool RobotModel::WithinLimits(const Eigen::VectorXd& q, double tolerance) const {
  if (q.size() != dof()) return false;
  for (int i = 0; i < dof(); ++i) {
    if (q(i) < joints_[i].limits.position_min - tolerance ||
        q(i) > joints_[i].limits.position_max + tolerance) {
      return false;
    }
  }
  return true;
}

RobotModel RobotModel::WithScaledInertials(double factor) const {
  if (!(factor > 0.0)) throw std::invalid_argument("WithScaledInertials: factor must be > 0");
  RobotModel copy = *this;
  for (Body& body : copy.bodies_) {
    body.inertia.mass *= factor;
    body.inertia.inertia_about_com *= factor;
    body.spatial = SpatialInertia::From(body.inertia);
  }
  return copy;
}

RobotModel RobotModel::WithBodyInertia(int body, const Inertia& inertia_in_link) const {
  if (body < 0 || body >= dof()) throw std::invalid_argument("WithBodyInertia: body index out of range");
  std::string why;
  if (!inertia_in_link.IsPhysical(&why)) {
    throw std::invalid_argument("WithBodyInertia: body of joint '" + joints_[body].name + "': " + why);
  }
  RobotModel copy = *this;
  Body& b = copy.bodies_[body];
  b.inertia = inertia_in_link.Transformed(b.X_link_body.inverse());
  b.spatial = SpatialInertia::From(b.inertia);
  return copy;
}

RobotModel RobotModel::WithPayload(const Payload& payload) const {
  std::string why;
  if (!payload.IsValid(&why)) throw std::invalid_argument("WithPayload: " + why);
  RobotModel copy = *this;
  if (payload.mass == 0.0) return copy;
  Body& b = copy.bodies_.back();
  b.inertia = b.inertia +
              Inertia{payload.mass, payload.com_in_tcp, payload.inertia_about_com}.Transformed(X_body_tcp_);
  b.spatial = SpatialInertia::From(b.inertia);
  return copy;
}

RobotModel RobotModel::WithToolOffset(const Eigen::Isometry3d& X_tip_tcp) const {
  RobotModel copy = *this;
  copy.X_tip_tcp_ = X_tip_tcp;
  copy.X_body_tcp_ = copy.links_[copy.tip_link_].X_body_link * X_tip_tcp;
  return copy;
}

RobotModel RobotModel::WithArmature(const Eigen::VectorXd& armature) const {
  if (armature.size() != dof() || (armature.array() < 0.0).any()) {
    throw std::invalid_argument("WithArmature: need dof() non-negative values");
  }
  RobotModel copy = *this;
  for (int i = 0; i < dof(); ++i) copy.joints_[i].armature = armature(i);
  return copy;
}

RobotModel RobotModel::WithLinkSpheres(int link, const std::vector<Sphere>& spheres) const {
  if (link < 0 || link >= static_cast<int>(links_.size()))
    throw std::invalid_argument("WithLinkSpheres: link index " + std::to_string(link) +
                                " is not one of the " + std::to_string(links_.size()) + " links");
  for (const Sphere& s : spheres)
    if (!s.centre_in_link.allFinite() || !(s.radius > 0.0) || !std::isfinite(s.radius))
      throw std::invalid_argument("WithLinkSpheres: every sphere needs a finite centre and a radius > 0");
  RobotModel copy = *this;
  copy.links_[link].spheres.insert(copy.links_[link].spheres.end(), spheres.begin(), spheres.end());
  return copy;
}

}  // namespace hcm::robot
