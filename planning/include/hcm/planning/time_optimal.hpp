// Time-optimal timing of a joint-space waypoint path that does not stop at interior waypoints.
//
// Two steps:
//  1. BlendedPath: the polyline through the waypoints with every interior corner replaced by a blend from
//     w - l*u_in to w + l*u_out whose tangent is the smoothstep m(λ) = 3λ² - 2λ³ between the unit directions
//     (a quartic; as a quintic Bézier its control points lie on the two legs of the corner, so the blend
//     stays in the triangle of the corner), with zero second derivative at both ends: the path q(s) is C² in
//     its parameter s (unit speed on the lines), curvature included, and |dq/ds| >= cos(turn / 2). The blend
//     half-length l is the largest that keeps the blend within `max_deviation` (joint-space Euclidean
//     distance, rad) of the polyline, using at most half of a segment it shares with another blend (all of an
//     end segment). Corners sharper than `max_turn_angle` are not blended: the path is split there and the
//     motion rests at that waypoint (as PolylineTrajectory does at every one).
//  2. TimeOptimalTrajectory: on each rest-to-rest section, s(t) is the time-optimal timing under
//     |qd_i| <= v_i and |qdd_i| <= a_i by reachability analysis (TOPP-RA: backward pass of the largest
//     controllable s-dot², forward pass with the largest feasible path acceleration; grid at grid_step,
//     >= grid_per_blend intervals per blend; the acceleration limits imposed at both ends of every grid
//     interval; piecewise-constant path acceleration). With jerk limits: a velocity cap and an acceleration
//     bound from the path's own share of the jerk (|3 q'' s-dot s-dot-dot + q''' s-dot³| <= j / 2), then a
//     moving-average (FIR) filter of s(t) of width T_f = max_i a_i / j_i: s-dot-dot becomes continuous, the
//     path jerk piecewise constant, and the section ends at rest with zero acceleration T_f later. (For a
//     straight line that filter turns the optimal trapezoid into the optimal double-S when the acceleration
//     phase lasts >= T_f; a single straight section is therefore timed by RestToRestProfile directly.) A
//     dense check follows; where it finds a limit exceeded, the limits are lowered on the grid points under
//     that sample's filter window and the section is timed again (max_refinements times); what still exceeds
//     is removed by stretching the section's time uniformly (time_stretch()).
//
// What is guaranteed (contract):
//  * the executed q(t) lies on the BlendedPath (deviation from the polyline <= max_deviation, rad);
//  * q and qd are continuous in t; with jerk limits qdd is continuous too and qddd bounded (piecewise
//    continuous); without them qdd jumps where the bang-bang timing switches;
//  * rest (qd = 0, and qdd = 0 with jerk limits) at t = 0 and t = duration(); q(0) and q(duration()) are the
//    first and last waypoints;
//  * at every sample of the check (check_step, 0.5 ms by default): |qd_i| + h |qdd_i| <= v_i,
//    |qdd_i| + h |qddd_i| <= a_i (h = half a step: a first-order bound on what lies between samples) and
//    |qddd_i| <= 0.99 j_i. Between samples the jerk of a blend can change faster than that margin covers; the
//    tests (finite differences at 0.1 ms) saw at most 0.2 % above a limit.
// Not handled here: joint position limits (box limits that hold at the waypoints hold on the path, which
// stays in the convex hull of the waypoints), torque limits (the controller's path-speed analysis slows the
// reference where torque would be exceeded; planning::ValidateTrajectory does not check torque).
//
// Units: rad (m for prismatic joints), s; limits per joint, > 0 and finite.
#pragma once

#include <Eigen/Core>
#include <array>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "hcm/planning/trajectory.hpp"

namespace hcm::planning {

struct BlendOptions {
  double max_deviation = 0.05;  // rad, joint-space distance of a blend from the polyline (>= 0; 0 = none)
  double max_turn_angle = 2.7;  // rad, corners turning more than this are not blended (rest there), (0, π]
  bool IsValid(std::string* why) const;
};

// One rest-to-rest stretch of C² path: q(s), s in [0, length()].
class BlendedPath {
 public:
  // `waypoints`: >= 2 after dropping consecutive duplicates (distance <= 1e-12), all of one size, with no
  // corner sharper than max_turn_angle (TimeOptimalTrajectory splits there). Throws std::invalid_argument
  // otherwise or for invalid options.
  BlendedPath(std::vector<Eigen::VectorXd> waypoints, const BlendOptions& options);
  int dof() const { return dof_; }
  double length() const { return piece_start_.back(); }
  // q(s) and its derivatives d/ds, d²/ds², d³/ds³ (s clamped to [0, length()]); outputs may be null.
  void Evaluate(double s, Eigen::VectorXd* q, Eigen::VectorXd* dq, Eigen::VectorXd* ddq,
                Eigen::VectorXd* dddq) const;
  // Largest distance of a blend from the polyline (rad), measured on 200 samples per blend.
  double deviation() const { return deviation_; }
  // Number of blended corners.
  int blends() const { return blends_; }
  // Piece boundaries in s (lines and blends alternate; zero-length lines are dropped).
  const std::vector<double>& piece_starts() const { return piece_start_; }
  bool piece_is_blend(size_t piece) const { return pieces_.at(piece).blend; }
  const std::vector<Eigen::VectorXd>& waypoints() const { return waypoints_; }
  // Configurations along the path from q(0) to q(length()), consecutive ones at most `max_joint_step` apart
  // in every joint (rad, > 0), for collision checks of the executed path.
  std::vector<Eigen::VectorXd> Sample(double max_joint_step) const;

 private:
  struct Piece {
    bool blend = false;
    Eigen::VectorXd origin;       // line: start point; blend: the corner waypoint w
    Eigen::VectorXd u_in, u_out;  // line: direction (u_in); blend: unit directions in and out
    double half_length = 0.0;     // blend: l (the piece has length 2 l)
  };
  int dof_ = 0;
  std::vector<Eigen::VectorXd> waypoints_;
  std::vector<Piece> pieces_;
  std::vector<double> piece_start_;  // size pieces_ + 1
  double deviation_ = 0.0;
  double max_tangent_ = 1.0;  // max over the path of max_i |dq_i/ds|
  int blends_ = 0;
};

// The rest-to-rest sections of a waypoint list as TimeOptimalTrajectory makes them: split at corners that
// turn more than blend.max_turn_angle (or everywhere when blend.max_deviation is 0), each a BlendedPath.
// Throws std::invalid_argument for no waypoints, mismatched sizes, non-finite values or invalid options.
std::vector<BlendedPath> BlendedSections(const std::vector<Eigen::VectorXd>& waypoints,
                                         const BlendOptions& blend);

struct TimeOptimalOptions {
  BlendOptions blend;
  bool use_jerk = true;      // filter the timing for continuous acceleration within the jerk limits
  double grid_step = 0.01;   // rad of path parameter between TOPP grid points (> 0) ...
  int grid_per_blend = 24;   // ... and at least this many grid intervals per blend (>= 1)
  double check_step = 5e-4;  // s between the samples of the limit check (> 0)
  int max_refinements = 6;   // re-timings with tightened limits before the final uniform stretch (>= 0)
  bool IsValid(std::string* why) const;
};

// A TOPP-timed trajectory along the BlendedPath(s) of a waypoint list.
class TimeOptimalTrajectory : public Trajectory {
 public:
  // Throws std::invalid_argument for no waypoints, mismatched sizes, non-finite values, invalid limits or
  // invalid options (the message names the problem). One waypoint (or all equal) gives a trajectory of
  // duration 0 at rest.
  TimeOptimalTrajectory(std::vector<Eigen::VectorXd> waypoints, const KinematicLimits& limits,
                        const TimeOptimalOptions& options = {});
  // The same timing on sections made by BlendedSections (options.blend is then not used); each section must
  // start where the previous one ends. Throws std::invalid_argument otherwise.
  static std::shared_ptr<TimeOptimalTrajectory> FromSections(std::vector<BlendedPath> sections,
                                                             const KinematicLimits& limits,
                                                             const TimeOptimalOptions& options = {});
  ~TimeOptimalTrajectory() override;
  int dof() const override { return dof_; }
  double duration() const override;
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                Eigen::VectorXd* qddd) const override;

  // The rest-to-rest sections (split at corners sharper than max_turn_angle).
  const std::vector<BlendedPath>& paths() const { return paths_; }
  // Configurations along the executed path (all sections), at most max_joint_step apart per joint.
  std::vector<Eigen::VectorXd> SamplePath(double max_joint_step) const;
  // Largest blend deviation from the polyline over all sections (rad).
  double deviation() const;
  // Uniform stretch applied after the refinements (>= 1; 1 = none needed).
  double time_stretch() const { return stretch_; }
  // Width of the FIR filter (s; 0 without jerk limits).
  double filter_width() const { return filter_width_; }

 private:
  struct Section;
  TimeOptimalTrajectory() = default;
  void InitFromSections(std::vector<BlendedPath> sections, const KinematicLimits& limits,
                        const TimeOptimalOptions& options);
  void Time(const KinematicLimits& limits, const TimeOptimalOptions& options);
  int dof_ = 0;
  Eigen::VectorXd rest_;  // the single configuration when there is no motion
  std::vector<BlendedPath> paths_;
  std::vector<std::unique_ptr<Section>> sections_;
  std::vector<double> section_start_;  // in stretched time, size sections_ + 1
  double stretch_ = 1.0;
  double filter_width_ = 0.0;
};

// The fastest jerk-limited stop of every joint from a moving state (q, qd, qdd) to rest: each joint on its
// own, jerk -J (in the braking direction) until its deceleration peaks (at most a_i), a constant-deceleration
// phase when the peak reaches a_i, then jerk +J to zero acceleration at zero velocity (the time-optimal
// scalar stop; when the present acceleration already overshoots, the braking direction is reversed). The
// joints stop at different times and then hold; duration() is the latest. q, qd, qdd are continuous and equal
// the given state at t = 0 (C² with the motion it interrupts); |qddd_i| <= j_i, |qdd_i| <= max(a_i,
// |qdd_i(0)|). The stopping path is not the interrupted path: check it (ValidateTrajectory) before use.
// Throws std::invalid_argument for mismatched sizes, non-finite values or invalid limits.
class JerkLimitedStop : public Trajectory {
 public:
  JerkLimitedStop(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                  const KinematicLimits& limits);
  int dof() const override { return static_cast<int>(q0_.size()); }
  double duration() const override { return duration_; }
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                Eigen::VectorXd* qddd) const override;
  // Where the motion comes to rest.
  Eigen::VectorXd RestPosition() const;

 private:
  struct Phase {
    double t_end = 0.0, jerk = 0.0;    // phase ends at t_end (s from the stop's start)
    double q = 0.0, v = 0.0, a = 0.0;  // state at the phase's start
  };
  Eigen::VectorXd q0_;
  std::vector<std::array<Phase, 3>> phases_;  // per joint
  std::vector<double> rest_q_;
  double duration_ = 0.0;
};

// What ChooseBlendedTiming produced.
struct BlendedTimingResult {
  std::shared_ptr<const Trajectory> trajectory;  // never null
  bool blended = false;                          // a TimeOptimalTrajectory (else the PolylineTrajectory)
  double deviation = 0.0;                        // rad, blend deviation of the accepted path (0 if none)
  int attempts = 0;                              // blended paths tried
  std::string note;                              // why the polyline was kept, when it was
};

// The faster of PolylineTrajectory(waypoints) and a TimeOptimalTrajectory whose executed path `accept`s
// (e.g. collision-free and within a Cartesian deviation): the blend deviation starts at
// options.blend.max_deviation and is halved after each rejected path, `attempts` tries at most (>= 1). The
// blended one is taken only when it is also shorter than `must_beat` (s; e.g. another planner's result), and
// the search stops at the first blended timing that is not (smaller deviations are slower). The polyline
// itself is not checked here (the caller has). `path_accept` (optional) judges each deviation's sections
// (BlendedSections) before they are timed — a cheap geometric check that saves the timing of rejected
// paths; a rejection halves the deviation as `accept`'s does. Throws as the two constructors do.
BlendedTimingResult ChooseBlendedTiming(
    const std::vector<Eigen::VectorXd>& waypoints, const KinematicLimits& limits,
    const TimeOptimalOptions& options, const std::function<bool(const TimeOptimalTrajectory&)>& accept,
    int attempts = 4, double must_beat = std::numeric_limits<double>::infinity(),
    const std::function<bool(const std::vector<BlendedPath>&)>& path_accept = {});

}  // namespace hcm::planning
