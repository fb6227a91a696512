// hcm-bench-dynamics: times FK + Jacobian, RNEA, CRBA, ABA and IK of hcm::robot against orocos-KDL in the
// same run, for the UR5e, the Panda and the SCARA of datasets/robots/.
//   hcm-bench-dynamics [--json PATH] [--quick]
// Each row is the median over batches of the per-call mean (dynamics: batches of 200 calls over 200
// random states); IK rows are the median (p50) of single solves over random reachable poses.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfdsolver_recursive_newton_euler.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "bench_cli.hpp"
#include "hcm/robot/dynamics.hpp"
#include "hcm/robot/ik.hpp"
#include "hcm/robot/kinematics.hpp"
#include "kdl_from_urdf.hpp"

namespace {

using namespace hcm::robot;
using Clock = std::chrono::steady_clock;

volatile double g_sink = 0.0;

template <class F>
double MedianPerCallUs(int batches, int calls, F&& f) {
  std::vector<double> per_call;
  for (int b = 0; b < batches; ++b) {
    const auto t0 = Clock::now();
    for (int k = 0; k < calls; ++k) f(k);
    per_call.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / calls);
  }
  std::nth_element(per_call.begin(), per_call.begin() + per_call.size() / 2, per_call.end());
  return per_call[per_call.size() / 2];
}

template <class F>
double MedianSingleUs(int count, F&& f) {
  std::vector<double> times;
  for (int k = 0; k < count; ++k) {
    const auto t0 = Clock::now();
    f(k);
    times.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  return times[times.size() / 2];
}

struct Row {
  std::string robot, op;
  double hcm_us;
  std::optional<double> kdl_us;
};

KDL::JntArray ToKdl(const Eigen::VectorXd& v) {
  KDL::JntArray out(v.size());
  out.data = v;
  return out;
}

void BenchRobot(const std::string& robot, const std::string& tip, bool quick, std::vector<Row>& rows) {
  const std::string path = std::string(HCM_SOURCE_DIR) + "/datasets/robots/" + robot + ".urdf";
  const RobotModel model = RobotModel::FromUrdfFile(path);
  const int n = model.dof();
  std::vector<double> armature(n);
  for (int i = 0; i < n; ++i) armature[i] = model.joints()[i].armature;
  const KDL::Chain chain = hcm::robot::testing::KdlChainFromUrdf(path, tip, armature);
  RobotData data(model);
  const int states = 200, batches = quick ? 20 : 200;
  std::mt19937 rng(42);
  std::vector<Eigen::VectorXd> q(states), qd(states), qdd(states);
  std::vector<KDL::JntArray> kq(states), kqd(states), kqdd(states);
  for (int s = 0; s < states; ++s) {
    q[s].resize(n);
    for (int i = 0; i < n; ++i) {
      const double lo = std::max(model.joints()[i].limits.position_min, -M_PI);
      const double hi = std::min(model.joints()[i].limits.position_max, M_PI);
      q[s](i) = std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    qd[s] = Eigen::VectorXd::Random(n);
    qdd[s] = Eigen::VectorXd::Random(n);
    kq[s] = ToKdl(q[s]);
    kqd[s] = ToKdl(qd[s]);
    kqdd[s] = ToKdl(qdd[s]);
  }
  const KDL::Vector gravity(0, 0, -9.81);
  KDL::ChainFkSolverPos_recursive kdl_fk(chain);
  KDL::ChainJntToJacSolver kdl_jac(chain);
  KDL::ChainIdSolver_RNE kdl_rne(chain, gravity);
  KDL::ChainDynParam kdl_dyn(chain, gravity);
  KDL::ChainFdSolver_RNE kdl_fd(chain, gravity);
  KDL::Frame frame;
  KDL::Jacobian jac(n);
  KDL::JntArray tau(n), out(n);
  KDL::JntSpaceInertiaMatrix M(n);
  KDL::Wrenches wrenches(chain.getNrOfSegments(), KDL::Wrench::Zero());

  auto add = [&](const char* op, double hcm_us, std::optional<double> kdl_us) {
    rows.push_back({robot, op, hcm_us, kdl_us});
  };
  add("fk_jacobian",
      MedianPerCallUs(batches, states,
                      [&](int s) {
                        ForwardKinematics(model, data, q[s]);
                        g_sink = g_sink + TcpJacobian(model, data, JacobianFrame::kWorldAligned)(0, 0);
                      }),
      MedianPerCallUs(batches, states, [&](int s) {
        kdl_fk.JntToCart(kq[s], frame);
        kdl_jac.JntToJac(kq[s], jac);
        g_sink = g_sink + jac(0, 0) + frame.p.x();
      }));
  add("rnea",
      MedianPerCallUs(batches, states,
                      [&](int s) { g_sink = g_sink + Rnea(model, data, q[s], qd[s], qdd[s])(0); }),
      MedianPerCallUs(batches, states, [&](int s) {
        kdl_rne.CartToJnt(kq[s], kqd[s], kqdd[s], wrenches, tau);
        g_sink = g_sink + tau(0);
      }));
  add("crba",
      MedianPerCallUs(batches, states, [&](int s) { g_sink = g_sink + Crba(model, data, q[s])(0, 0); }),
      MedianPerCallUs(batches, states, [&](int s) {
        kdl_dyn.JntToMass(kq[s], M);
        g_sink = g_sink + M(0, 0);
      }));
  add("aba",
      MedianPerCallUs(batches, states,
                      [&](int s) { g_sink = g_sink + Aba(model, data, q[s], qd[s], qdd[s])(0); }),
      MedianPerCallUs(batches, states, [&](int s) {
        kdl_fd.CartToJnt(kq[s], kqd[s], kqdd[s], wrenches, out);
        g_sink = g_sink + out(0);
      }));

  // IK: random reachable targets; the seed is a fixed mid-range configuration (not the answer).
  const int poses = quick ? 200 : 2000;
  std::vector<Eigen::Isometry3d> targets(poses);
  std::vector<KDL::Frame> kdl_targets(poses);
  for (int k = 0; k < poses; ++k) {
    const Eigen::VectorXd perturbed = q[k % states] + 0.01 * Eigen::VectorXd::Random(n);
    ForwardKinematics(model, data, perturbed.cwiseMax(model.PositionMin()).cwiseMin(model.PositionMax()));
    targets[k] = data.X_base_tcp;
    // KDL's chain ends at the tip link; our TCP equals the tip here (no tool offset in these files).
    Eigen::Matrix4d m = targets[k].matrix();
    kdl_targets[k] = KDL::Frame(
        KDL::Rotation(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)),
        KDL::Vector(m(0, 3), m(1, 3), m(2, 3)));
  }
  Eigen::VectorXd seed = 0.5 * (model.PositionMin().cwiseMax(-M_PI) + model.PositionMax().cwiseMin(M_PI));
  if (robot == "panda") seed << 0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785;
  NumericIk ik(model);
  int ok = 0;
  const double hcm_ik = MedianSingleUs(poses, [&](int k) { ok += ik.Solve(targets[k], seed).ok() ? 1 : 0; });
  // KDL's Levenberg–Marquardt position IK (no joint limits), default tolerances, same seed.
  Eigen::Matrix<double, 6, 1> weights;
  weights << 1, 1, 1, 0.1, 0.1, 0.1;
  KDL::ChainIkSolverPos_LMA kdl_ik(chain, weights);
  int kdl_ok = 0;
  const KDL::JntArray kseed = ToKdl(seed);
  const double kdl_ik_us = MedianSingleUs(poses, [&](int k) {
    KDL::JntArray result(n);
    kdl_ok += kdl_ik.CartToJnt(kseed, kdl_targets[k], result) >= 0 ? 1 : 0;
  });
  add("ik_numeric", hcm_ik, kdl_ik_us);
  std::fprintf(stderr, "%s ik_numeric: hcm solved %d/%d, KDL LMA solved %d/%d\n", robot.c_str(), ok, poses,
               kdl_ok, poses);
  if (model.analytic_ik().type == "ur6r") {
    const UrAnalyticIk analytic(model);
    Eigen::Matrix<double, 6, 8> branches;
    add("ik_analytic",
        MedianPerCallUs(batches, poses / 10,
                        [&](int k) { g_sink = g_sink + analytic.SolveAllBranches(targets[k], branches); }),
        std::nullopt);
  } else if (model.analytic_ik().type == "scara") {
    const ScaraAnalyticIk analytic(model);
    add("ik_analytic",
        MedianSingleUs(poses, [&](int k) { g_sink = g_sink + analytic.Solve(targets[k]).solutions.size(); }),
        std::nullopt);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path;
  bool quick = false;
  CLI::App app{"Dynamics and kinematics per call, hcm beside KDL, on the UR5e, the Panda and the SCARA.",
               "hcm-bench-dynamics"};
  app.add_flag("--quick", quick, "fewer repetitions");
  app.add_option("--json", json_path, "write the results as JSON");
  if (const auto rc = hcm::bench::ParseCommandLine(app, argc, argv)) return *rc;
  std::vector<Row> rows;
  BenchRobot("ur5e", "tool0", quick, rows);
  BenchRobot("panda", "panda_link8", quick, rows);
  BenchRobot("scara", "flange", quick, rows);
  std::printf("%-6s %-12s %10s %10s %8s\n", "robot", "op", "hcm_us", "kdl_us", "speedup");
  for (const Row& r : rows) {
    if (r.kdl_us) {
      std::printf("%-6s %-12s %10.3f %10.3f %7.2fx\n", r.robot.c_str(), r.op.c_str(), r.hcm_us, *r.kdl_us,
                  *r.kdl_us / r.hcm_us);
    } else {
      std::printf("%-6s %-12s %10.3f %10s %8s\n", r.robot.c_str(), r.op.c_str(), r.hcm_us, "-", "-");
    }
  }
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    if (!out) {
      std::fprintf(stderr, "cannot write %s\n", json_path.c_str());
      return 1;
    }
    out << "{\"rows\": [";
    for (size_t i = 0; i < rows.size(); ++i) {
      char buffer[256];
      std::snprintf(buffer, sizeof(buffer),
                    "%s{\"robot\": \"%s\", \"op\": \"%s\", \"hcm_us\": %.4f, \"kdl_us\": ", i ? ", " : "",
                    rows[i].robot.c_str(), rows[i].op.c_str(), rows[i].hcm_us);
      out << buffer;
      if (rows[i].kdl_us) {
        std::snprintf(buffer, sizeof(buffer), "%.4f}", *rows[i].kdl_us);
        out << buffer;
      } else {
        out << "null}";
      }
    }
    out << "]}\n";
  }
  return 0;
}
