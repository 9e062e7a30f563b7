#include "scenes/physics.h"

#include <btBulletCollisionCommon.h>
#include <btBulletDynamicsCommon.h>
#include <BulletCollision/CollisionShapes/btShapeHull.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <vector>

namespace testbed {
namespace {

constexpr double kScale = 10.0;  // Bullet units per metre

btVector3 ToBt(const Eigen::Vector3d& v) {
  return btVector3(btScalar(v.x() * kScale), btScalar(v.y() * kScale), btScalar(v.z() * kScale));
}

// Unique vertex positions per connected component (welded at 0.1 mm), object frame.
std::vector<std::vector<Eigen::Vector3d>> ConvexParts(const Mesh& mesh) {
  const double q = 1e-4;
  std::map<std::tuple<long, long, long>, int> weld;
  std::vector<int> welded(mesh.positions.size());
  std::vector<Eigen::Vector3d> unique;
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const Eigen::Vector3f& p = mesh.positions[i];
    const auto key = std::make_tuple(std::lround(p.x() / q), std::lround(p.y() / q),
                                     std::lround(p.z() / q));
    auto it = weld.find(key);
    if (it == weld.end()) {
      it = weld.emplace(key, static_cast<int>(unique.size())).first;
      unique.push_back(p.cast<double>());
    }
    welded[i] = it->second;
  }
  std::vector<int> parent(unique.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const int a = find(welded[t[0]]), b = find(welded[t[1]]), c = find(welded[t[2]]);
    parent[b] = a;
    parent[find(c)] = a;
  }
  std::map<int, int> part_of_root;
  std::vector<std::vector<Eigen::Vector3d>> parts;
  for (std::size_t i = 0; i < unique.size(); ++i) {
    const int r = find(static_cast<int>(i));
    auto it = part_of_root.find(r);
    if (it == part_of_root.end()) {
      it = part_of_root.emplace(r, static_cast<int>(parts.size())).first;
      parts.emplace_back();
    }
    parts[it->second].push_back(unique[i]);
  }
  // Degenerate parts (fewer than 4 points) cannot make a hull: merge them into the first.
  std::vector<std::vector<Eigen::Vector3d>> good;
  std::vector<Eigen::Vector3d> rest;
  for (auto& p : parts) {
    if (p.size() >= 4) good.push_back(std::move(p));
    else rest.insert(rest.end(), p.begin(), p.end());
  }
  if (good.empty()) {
    good.push_back(rest);
  } else {
    good[0].insert(good[0].end(), rest.begin(), rest.end());
  }
  return good;
}

struct BodyShape {
  std::vector<std::unique_ptr<btCollisionShape>> owned;  // children first, root last
  btCollisionShape* root = nullptr;
  Eigen::Vector3d com_in_obj = Eigen::Vector3d::Zero();  // metres
  double volume = 0;                                     // bounding box, m^3
};

std::unique_ptr<btConvexHullShape> HullOf(const std::vector<Eigen::Vector3d>& pts_in_com,
                                          const SettleOptions& opt) {
  auto hull = std::make_unique<btConvexHullShape>();
  for (const Eigen::Vector3d& p : pts_in_com) hull->addPoint(ToBt(p), false);
  hull->recalcLocalAabb();
  if (static_cast<int>(pts_in_com.size()) > opt.max_hull_vertices) {
    hull->setMargin(0);  // so the support points are the vertices themselves
    btShapeHull simplify(hull.get());
    simplify.buildHull(0, /*highres=*/1);
    auto simple = std::make_unique<btConvexHullShape>();
    for (int i = 0; i < simplify.numVertices(); ++i) {
      simple->addPoint(simplify.getVertexPointer()[i], false);
    }
    simple->recalcLocalAabb();
    hull = std::move(simple);
  }
  hull->setMargin(btScalar(opt.margin * kScale));
  return hull;
}

BodyShape MakeShape(const Mesh& mesh, const SettleOptions& opt) {
  BodyShape s;
  const auto parts = ConvexParts(mesh);
  std::size_t n = 0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
  for (const auto& part : parts) {
    for (const Eigen::Vector3d& p : part) {
      s.com_in_obj += p;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      ++n;
    }
  }
  s.com_in_obj /= std::max<std::size_t>(n, 1);
  const Eigen::Vector3d size = (hi - lo).cwiseMax(Eigen::Vector3d::Constant(1e-3));
  s.volume = size.prod();
  auto shifted = [&](const std::vector<Eigen::Vector3d>& part) {
    std::vector<Eigen::Vector3d> out;
    out.reserve(part.size());
    for (const Eigen::Vector3d& p : part) out.push_back(p - s.com_in_obj);
    return out;
  };
  if (parts.size() == 1) {
    s.owned.push_back(HullOf(shifted(parts[0]), opt));
  } else {
    auto compound = std::make_unique<btCompoundShape>(/*enableDynamicAabbTree=*/false);
    for (const auto& part : parts) {
      s.owned.push_back(HullOf(shifted(part), opt));
      btTransform id;
      id.setIdentity();
      compound->addChildShape(id, s.owned.back().get());
    }
    compound->setMargin(btScalar(opt.margin * kScale));
    s.owned.push_back(std::move(compound));
  }
  s.root = s.owned.back().get();
  return s;
}

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

Eigen::Matrix3d UniformRandomRotation(RandomStream& rng) {
  const double u1 = rng.Uniform(), u2 = rng.Uniform(), u3 = rng.Uniform();
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(b * std::cos(2 * M_PI * u3), a * std::sin(2 * M_PI * u2),
                             a * std::cos(2 * M_PI * u2), b * std::sin(2 * M_PI * u3));
  return q.normalized().toRotationMatrix();
}

bool SettleOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& field, double v, const std::string& c) {
    if (error) *error = "SettleOptions." + field + " = " + Num(v) + ": " + c;
    return false;
  };
  if (!gravity.allFinite()) return fail("gravity", gravity.norm(), "must be finite");
  if (steps < 1) return fail("steps", steps, "must be >= 1");
  if (!(time_step > 0 && time_step <= 0.1)) return fail("time_step", time_step, "must be in (0, 0.1] s");
  if (!(max_time_s > 0)) return fail("max_time_s", max_time_s, "must be > 0");
  if (!(friction >= 0)) return fail("friction", friction, "must be >= 0");
  if (!(restitution >= 0 && restitution <= 1)) return fail("restitution", restitution, "must be in [0, 1]");
  if (!(density > 0)) return fail("density", density, "must be > 0");
  if (!(drop_gap >= 0)) return fail("drop_gap", drop_gap, "must be >= 0");
  if (max_hull_vertices < 8) return fail("max_hull_vertices", max_hull_vertices, "must be >= 8");
  if (!(margin >= 0 && margin <= 0.01)) return fail("margin", margin, "must be in [0, 0.01] m");
  if (rest_steps < 1) return fail("rest_steps", rest_steps, "must be >= 1");
  if (bin) {
    if (!(bin_size_x > 0)) return fail("bin_size_x", bin_size_x, "must be > 0");
    if (!(bin_size_y > 0)) return fail("bin_size_y", bin_size_y, "must be > 0");
    if (!(bin_height > 0)) return fail("bin_height", bin_height, "must be > 0");
    if (!(bin_wall_thickness > 0)) return fail("bin_wall_thickness", bin_wall_thickness, "must be > 0");
  }
  return true;
}

namespace {

// The Bullet world of one SettleScene call: the table plane and bin walls (static), one
// rigid body per instance (dynamic, in scene order after the statics) and the report.
class SettleWorld {
 public:
  explicit SettleWorld(const SettleOptions& opt)
      : opt_(opt),
        dispatcher_(&config_),
        world_(&dispatcher_, &broadphase_, &solver_, &config_),
        max_steps_(std::min<long>(opt.steps,
                                  static_cast<long>(std::ceil(opt.max_time_s / opt.time_step)))) {
    world_.setGravity(ToBt(opt.gravity));
    world_.getSolverInfo().m_numIterations = 20;
    AddTableAndBin();
    first_dynamic_ = bodies_.size();
  }
  ~SettleWorld() {
    for (std::size_t b = bodies_.size(); b-- > 0;) world_.removeRigidBody(bodies_[b].get());
  }

  int max_steps() const { return max_steps_; }
  SettleReport& report() { return report_; }

  // Places instance `index` above the pile (see physics.h) and adds its body.
  void Drop(ObjectInstance& inst, std::size_t index, const ModelLibrary& library);
  // Steps until every dynamic body has been slow for rest_steps (or `budget` runs out).
  bool Simulate(int budget);
  // Writes the bodies' poses back into the scene's instances (and the largest speed).
  void ReadBack(Scene& scene);
  // Counts the contact points and their smallest distance.
  void MeasureContacts();

 private:
  void AddStatic(std::unique_ptr<btCollisionShape> shape, const btTransform& pose);
  void AddTableAndBin();
  // Bottom of the bounding sphere of radius `radius` dropped at `xy`: drop_gap above
  // the table and above every dynamic body whose bounding box reaches into its xy disc.
  double DropHeight(const Eigen::Vector2d& xy, double radius) const;
  void AddBody(const BodyShape& shape, const Eigen::Isometry3d& world_from_obj,
               const Eigen::Vector3d& com_world, double radius);

  const SettleOptions& opt_;
  btDefaultCollisionConfiguration config_;
  btCollisionDispatcher dispatcher_;
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  btDiscreteDynamicsWorld world_;
  std::vector<std::unique_ptr<btCollisionShape>> statics_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;
  std::vector<std::unique_ptr<btMotionState>> states_;
  std::size_t first_dynamic_ = 0;
  // Shapes per model (shared by instances of one model).
  std::map<int, BodyShape> shapes_;
  std::vector<Eigen::Vector3d> com_in_obj_;
  const int max_steps_;
  SettleReport report_;
};

void SettleWorld::AddStatic(std::unique_ptr<btCollisionShape> shape, const btTransform& pose) {
  btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, shape.get());
  info.m_startWorldTransform = pose;
  info.m_friction = btScalar(opt_.friction);
  info.m_restitution = btScalar(opt_.restitution);
  auto body = std::make_unique<btRigidBody>(info);
  world_.addRigidBody(body.get());
  statics_.push_back(std::move(shape));
  bodies_.push_back(std::move(body));
}

void SettleWorld::AddTableAndBin() {
  {
    btTransform id;
    id.setIdentity();
    auto plane = std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0));
    plane->setMargin(0);
    AddStatic(std::move(plane), id);
  }
  if (!opt_.bin) return;
  const double t = std::max(opt_.bin_wall_thickness, 0.05), h = opt_.bin_height;  // inner faces fixed
  const double hx = 0.5 * opt_.bin_size_x, hy = 0.5 * opt_.bin_size_y;
  const Eigen::Vector3d half_x(0.5 * t, hy + t, 0.5 * h), half_y(hx + t, 0.5 * t, 0.5 * h);
  const Eigen::Vector3d centres[4] = {{hx + 0.5 * t, 0, 0.5 * h}, {-hx - 0.5 * t, 0, 0.5 * h},
                                      {0, hy + 0.5 * t, 0.5 * h}, {0, -hy - 0.5 * t, 0.5 * h}};
  for (int k = 0; k < 4; ++k) {
    auto box = std::make_unique<btBoxShape>(ToBt(k < 2 ? half_x : half_y));
    box->setMargin(0);
    btTransform pose;
    pose.setIdentity();
    pose.setOrigin(ToBt(centres[k]));
    AddStatic(std::move(box), pose);
  }
}

bool SettleWorld::Simulate(int budget) {
  int slow = 0;
  for (int k = 0; k < budget && report_.steps < max_steps_; ++k) {
    world_.stepSimulation(btScalar(opt_.time_step), 0, btScalar(opt_.time_step));
    ++report_.steps;
    bool all_slow = true;
    for (std::size_t b = first_dynamic_; b < bodies_.size() && all_slow; ++b) {
      const btRigidBody& body = *bodies_[b];
      if (!body.isActive()) continue;
      all_slow = body.getLinearVelocity().length() / kScale < opt_.rest_linear_speed &&
                 body.getAngularVelocity().length() < opt_.rest_angular_speed;
    }
    slow = all_slow ? slow + 1 : 0;
    if (slow >= opt_.rest_steps) return true;
  }
  return false;
}

double SettleWorld::DropHeight(const Eigen::Vector2d& xy, double radius) const {
  double bottom = opt_.drop_gap;
  for (std::size_t b = first_dynamic_; b < bodies_.size(); ++b) {
    btVector3 lo, hi;
    bodies_[b]->getAabb(lo, hi);
    const Eigen::Vector2d blo(lo.x() / kScale, lo.y() / kScale), bhi(hi.x() / kScale, hi.y() / kScale);
    const Eigen::Vector2d nearest = xy.cwiseMax(blo).cwiseMin(bhi);
    if ((nearest - xy).norm() < radius) bottom = std::max(bottom, hi.z() / kScale + opt_.drop_gap);
  }
  return bottom;
}

void SettleWorld::AddBody(const BodyShape& shape, const Eigen::Isometry3d& world_from_obj,
                          const Eigen::Vector3d& com_world, double radius) {
  const double mass = opt_.density * shape.volume;
  btVector3 inertia(0, 0, 0);
  shape.root->calculateLocalInertia(btScalar(mass), inertia);
  const Eigen::Quaterniond q(world_from_obj.linear());
  btTransform pose(btQuaternion(btScalar(q.x()), btScalar(q.y()), btScalar(q.z()), btScalar(q.w())),
                   ToBt(com_world));
  states_.push_back(std::make_unique<btDefaultMotionState>(pose));
  btRigidBody::btRigidBodyConstructionInfo info(btScalar(mass), states_.back().get(), shape.root,
                                                inertia);
  info.m_friction = btScalar(opt_.friction);
  info.m_restitution = btScalar(opt_.restitution);
  info.m_rollingFriction = btScalar(0.001 * kScale);
  info.m_spinningFriction = btScalar(0.001 * kScale);
  info.m_linearDamping = btScalar(0.05);
  info.m_angularDamping = btScalar(0.1);
  auto body = std::make_unique<btRigidBody>(info);
  // Continuous collision detection against tunnelling of thin parts.
  body->setCcdMotionThreshold(btScalar(0.5 * radius * kScale));
  body->setCcdSweptSphereRadius(btScalar(0.2 * radius * kScale));
  world_.addRigidBody(body.get());
  bodies_.push_back(std::move(body));
}

void SettleWorld::Drop(ObjectInstance& inst, std::size_t index, const ModelLibrary& library) {
  const std::shared_ptr<const Model> model = library.Get(inst.obj_id);
  auto it = shapes_.find(inst.obj_id);
  if (it == shapes_.end()) it = shapes_.emplace(inst.obj_id, MakeShape(model->mesh, opt_)).first;
  const BodyShape& shape = it->second;
  double radius = 0;
  for (const Eigen::Vector3f& p : model->mesh.positions) {
    radius = std::max(radius, (p.cast<double>() - shape.com_in_obj).norm());
  }
  Eigen::Isometry3d world_from_obj = inst.world_from_obj;
  if (opt_.random_orientation) {
    RandomStream rng(HashKey({opt_.seed, static_cast<std::uint64_t>(index)}));
    world_from_obj.linear() = UniformRandomRotation(rng);
  }
  // Centre of mass above the xy drop point, its bounding sphere above the pile.
  const Eigen::Vector2d xy = (inst.world_from_obj * shape.com_in_obj).head<2>();
  const Eigen::Vector3d com_world(xy.x(), xy.y(), DropHeight(xy, radius) + radius);
  world_from_obj.translation() = com_world - world_from_obj.linear() * shape.com_in_obj;
  inst.world_from_obj = world_from_obj;
  com_in_obj_.push_back(shape.com_in_obj);
  AddBody(shape, world_from_obj, com_world, radius);
  for (std::size_t b = first_dynamic_; b < bodies_.size(); ++b) bodies_[b]->activate(true);
}

void SettleWorld::ReadBack(Scene& scene) {
  for (std::size_t b = first_dynamic_; b < bodies_.size(); ++b) {
    const std::size_t i = b - first_dynamic_;
    const btTransform& t = bodies_[b]->getWorldTransform();
    const btQuaternion q = t.getRotation();
    Eigen::Isometry3d world_from_com = Eigen::Isometry3d::Identity();
    world_from_com.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
    world_from_com.translation() =
        Eigen::Vector3d(t.getOrigin().x(), t.getOrigin().y(), t.getOrigin().z()) / kScale;
    Eigen::Isometry3d com_from_obj = Eigen::Isometry3d::Identity();
    com_from_obj.translation() = -com_in_obj_[i];
    scene.instances[i].world_from_obj = world_from_com * com_from_obj;
    report_.max_speed =
        std::max(report_.max_speed, double(bodies_[b]->getLinearVelocity().length()) / kScale);
  }
}

void SettleWorld::MeasureContacts() {
  world_.performDiscreteCollisionDetection();
  for (int m = 0; m < dispatcher_.getNumManifolds(); ++m) {
    const btPersistentManifold* manifold = dispatcher_.getManifoldByIndexInternal(m);
    for (int c = 0; c < manifold->getNumContacts(); ++c) {
      const double d = manifold->getContactPoint(c).getDistance() / kScale;
      if (report_.contacts == 0 || d < report_.min_contact_distance) report_.min_contact_distance = d;
      ++report_.contacts;
    }
  }
}

}  // namespace

SettleReport SettleScene(Scene& scene, const ModelLibrary& library, const SettleOptions& opt) {
  std::string error;
  if (!opt.IsValid(&error)) throw std::invalid_argument(error);
  if (scene.instances.empty()) {
    SettleReport report;
    report.at_rest = true;
    return report;
  }
  SettleWorld world(opt);
  // Objects are dropped one after the other (each onto the pile the earlier ones made),
  // with a share of the step budget each; then everything settles together.
  const int n = static_cast<int>(scene.instances.size());
  const int per_object = std::max(opt.rest_steps + 1, world.max_steps() / (2 * n));
  for (std::size_t i = 0; i < scene.instances.size(); ++i) {
    world.Drop(scene.instances[i], i, library);
    world.Simulate(per_object);
  }
  world.report().at_rest = world.Simulate(world.max_steps());
  world.ReadBack(scene);
  world.MeasureContacts();
  return world.report();
}

}  // namespace testbed
