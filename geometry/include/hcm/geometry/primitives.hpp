// Procedural meshes: basic primitives and the part shapes used by the simulated cell.
//
// All meshes are closed and outward-oriented (watertight) unless noted, in metres, in their own frame M
// described per function. Curved surfaces are tessellated with `segments` facets around the axis; the
// vertices lie exactly on the analytic surface, so a tessellated solid is slightly *inside* its analytic
// counterpart (volume and area converge as O(1/segments²)).
//
// Every function throws std::invalid_argument for non-finite or non-positive dimensions, inconsistent
// dimensions (an inner radius not smaller than the outer one, ...) or too few segments, naming the argument.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "hcm/geometry/triangle_mesh.hpp"

namespace hcm::geometry {

/// Box with edge lengths size (x, y, z), centred on the origin, axis-aligned. 8 vertices, 12 faces.
TriangleMesh MakeBox(const Eigen::Vector3d& size);

/// Solid cylinder of `radius` along z, centred on the origin: z ∈ [−length/2, length/2]. segments ≥ 3.
TriangleMesh MakeCylinder(double radius, double length, int segments = 32);

/// UV sphere centred on the origin: `segments` around z (≥ 3), `rings` from pole to pole (≥ 2);
/// poles on ±z.
TriangleMesh MakeSphere(double radius, int segments = 32, int rings = 16);

/// Capsule along z centred on the origin: a cylinder of `length` (between the hemisphere centres, ≥ 0)
/// capped by hemispheres of `radius`; total extent along z is length + 2·radius. `rings` per hemisphere
/// (≥ 1).
TriangleMesh MakeCapsule(double radius, double length, int segments = 32, int rings = 8);

/// Flat washer/ring along z centred on the origin: outer_radius > inner_radius > 0, z ∈ [−t/2, t/2].
TriangleMesh MakeWasher(double outer_radius, double inner_radius, double thickness, int segments = 48);

/// Hex nut along z centred on the origin: a hexagonal prism of `across_flats` width (corners on the x axis
/// at ±across_flats/√3, flats normal to ±y among others) with a cylindrical through hole of hole_radius
/// (< across_flats/2); z ∈ [−t/2, t/2]. `segments_per_side` (≥ 1) facets of the hole per hexagon side.
/// The thread is not modelled.
TriangleMesh MakeHexNut(double across_flats, double thickness, double hole_radius, int segments_per_side = 6);

/// Pin (dowel): a cylinder along z centred on the origin, with an optional 45° chamfer of `chamfer` metres
/// (0 = none, must be < radius and < length/2) at both ends.
TriangleMesh MakePin(double radius, double length, double chamfer = 0.0, int segments = 32);

/// L-bracket: an L-shaped plate profile extruded along y. Frame: origin at the outer corner of the L;
/// one flange runs along +x (x ∈ [0, leg_x], z ∈ [0, thickness]), the other along +z (x ∈ [0, thickness],
/// z ∈ [0, leg_z]); y ∈ [−width/2, width/2]. thickness < leg_x and < leg_z.
TriangleMesh MakeLBracket(double leg_x, double leg_z, double width, double thickness);

/// T-pipe (tee fitting): a straight tube (the run) along x, centred on the origin, x ∈ [−run_length/2,
/// run_length/2], and a branch tube along +z from the run's axis (z = 0) to z = branch_length; both of
/// outer_radius and inner_radius (bore). Approximation, stated plainly: the two tubes are separate closed
/// components that overlap at the junction (the branch's bore is closed off by the run's wall), so the
/// outside is right for rendering and sampling the outer surface, but Volume() counts the overlap twice and
/// some sampled points lie inside the other tube's wall. branch_length > outer_radius.
TriangleMesh MakeTPipe(double outer_radius, double inner_radius, double run_length, double branch_length,
                       int segments = 32);

/// Surface of revolution about z. `profile` holds (r, z) points that run counter-clockwise in the
/// (r, z) half-plane (the solid is on the left of the direction of travel; r ≥ 0). If closed, the last
/// point connects back to the first (e.g. a washer's rectangle); otherwise the first and last points must
/// have r = 0 (the poles on the axis) and every other point r > 0.
TriangleMesh MakeLathe(const std::vector<Eigen::Vector2d>& profile, int segments, bool closed);

/// Prism: a simple polygon in the xy-plane (counter-clockwise, star-shaped with respect to its first
/// vertex, which is used as the triangulation fan's apex) extruded from z0 to z1 > z0.
TriangleMesh MakePrism(const std::vector<Eigen::Vector2d>& polygon, double z0, double z1);

}  // namespace hcm::geometry
