#pragma once
// Physics settling (Bullet, behind this header): objects are dropped with random
// orientations from above the table (or into a bin) and simulated until they rest.
//
//   SettleOptions opt;               // defaults: Earth gravity, 1/240 s steps, no bin
//   opt.seed = HashKey({scene_seed, 4});
//   SettleReport r = SettleScene(scene, library, opt);   // moves scene.instances
//
// What happens to each instance (in scene order):
//   - with `random_orientation`, its rotation is replaced by a uniform random rotation
//     drawn from RandomStream(HashKey({seed, index})); its xy translation is kept (the
//     drop position), its z is replaced: the object's bounding sphere starts
//     `drop_gap` above the table or above the top of every earlier bounding sphere
//     whose xy disc it overlaps (so no two objects start interpenetrating);
//   - it becomes a rigid body (density `density`, centre of mass at the mean of its
//     unique vertices) whose collision shape is the convex hull of the mesh vertices
//     (simplified with btShapeHull when there are more than `max_hull_vertices`), or,
//     when the mesh has several connected components (welded at 0.1 mm; e.g. a
//     screwdriver's handle and shaft), a compound of one convex hull per component:
//     concave objects made of convex parts keep their concavity, a single concave
//     surface is approximated by its hull;
//   - the table is the static plane z = 0; a bin adds four static walls (boxes) whose
//     inner faces bound |x| <= bin_size_x / 2, |y| <= bin_size_y / 2.
// The world steps at the fixed `time_step` (single-threaded, no substeps) until every
// body is at rest for `rest_steps` consecutive steps, or `steps` steps, or `max_time_s`
// simulated seconds. Internally lengths are scaled by 10 (Bullet's tolerances suit
// objects of tens of units), which changes nothing physically.
//
// Deterministic: the result is a pure function of (scene, library meshes, options).
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "models/model_library.h"
#include "core/random.h"
#include "scenes/scene.h"

namespace testbed {

struct SettleOptions {
  Eigen::Vector3d gravity{0, 0, -9.81};  // m/s^2, world
  int steps = 4000;                      // maximum fixed steps
  double time_step = 1.0 / 240.0;        // seconds per step
  double max_time_s = 12.0;              // simulated seconds (not wall clock)
  double friction = 0.6;
  double restitution = 0.05;
  double density = 500;                  // kg/m^3 (only ratios matter)
  double drop_gap = 0.02;                // metres between stacked bounding spheres
  bool random_orientation = true;
  std::uint64_t seed = 0;
  int max_hull_vertices = 256;           // per convex part, before btShapeHull
  double margin = 0.0005;                // metres, Bullet collision margin
  int rest_steps = 30;                   // consecutive slow steps that count as rest
  double rest_linear_speed = 0.005;      // m/s
  double rest_angular_speed = 0.05;      // rad/s
  // Bin: four static walls around the drop area (inner size, height above z = 0).
  bool bin = false;
  double bin_size_x = 0.4, bin_size_y = 0.3, bin_height = 0.15;  // metres
  double bin_wall_thickness = 0.01;                              // metres
  // Returns false and names the field, its value and the constraint.
  bool IsValid(std::string* error) const;
};

struct SettleReport {
  int steps = 0;             // steps simulated
  bool at_rest = false;      // every body was at rest when it stopped
  double max_speed = 0;      // m/s, largest linear speed at the end
  // Smallest signed distance (metres) of any contact point between two bodies or a body
  // and the table / bin after settling (negative = penetration of the collision shapes).
  double min_contact_distance = 0;
  int contacts = 0;          // contact points at the end
};

// Settles every instance of `scene` (targets and distractors). Throws
// std::invalid_argument on bad options and std::out_of_range on an unknown model id.
SettleReport SettleScene(Scene& scene, const ModelLibrary& library, const SettleOptions& options);

// Uniform random rotation (Shoemake's method) from three draws of `rng`.
Eigen::Matrix3d UniformRandomRotation(RandomStream& rng);

}  // namespace testbed
