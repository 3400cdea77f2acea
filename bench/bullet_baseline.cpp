#include "bullet_baseline.h"

#include <stdexcept>

#ifdef PHYSFACE_HAVE_BULLET
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-variable"
#pragma GCC diagnostic ignored "-Wmisleading-indentation"
#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletDynamics/ConstraintSolver/btSequentialImpulseConstraintSolver.h>
#include <BulletSoftBody/btDefaultSoftBodySolver.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>
#include <LinearMath/btScalar.h>
#pragma GCC diagnostic pop
#endif

namespace physface {

#ifdef PHYSFACE_HAVE_BULLET

bool bullet_available() { return true; }
std::string bullet_description() {
  return "Bullet " + std::to_string(btGetVersion()) + (sizeof(btScalar) == 8 ? " (double)" : " (float, Debian's default build)");
}

struct BulletSoftBodyBaseline::Impl {
  btSoftBodyRigidBodyCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDefaultSoftBodySolver soft_solver;
  btSoftRigidDynamicsWorld world{&dispatcher, &broadphase, &solver, &config, &soft_solver};
  btSoftBody* body = nullptr;
  ~Impl() {
    if (body) {
      world.removeSoftBody(body);
      delete body;
    }
  }
};

BulletSoftBodyBaseline::BulletSoftBodyBaseline(const FaceModel& m, const Matrix3X& x0) : impl_(std::make_unique<Impl>()) {
  Impl& b = *impl_;
  b.world.setGravity(btVector3(0, 0, 0));
  btSoftBodyWorldInfo& info = b.world.getWorldInfo();
  info.m_gravity.setValue(0, 0, 0);
  info.m_sparsesdf.Initialize();
  std::vector<btVector3> x(static_cast<std::size_t>(m.n_nodes));
  std::vector<btScalar> mass(static_cast<std::size_t>(m.n_nodes));
  for (Index n = 0; n < m.n_nodes; ++n) {
    x[n] = btVector3(btScalar(x0(0, n)), btScalar(x0(1, n)), btScalar(x0(2, n)));
    mass[n] = m.node_inv_mass[n] > 0 ? btScalar(m.node_mass[n]) : btScalar(0);  // 0: pinned
  }
  b.body = new btSoftBody(&info, static_cast<int>(m.n_nodes), x.data(), mass.data());
  btSoftBody::Material* mat = b.body->appendMaterial();
  mat->m_kLST = 1;
  mat->m_kAST = 0;
  mat->m_kVST = 0;
  for (Index k = 0; k < m.n_springs; ++k) {
    b.body->appendLink(static_cast<int>(m.spring_i[k]), static_cast<int>(m.spring_j[k]), mat);
    // rest length as in the physface model (appendLink takes the current distance)
    b.body->m_links[b.body->m_links.size() - 1].m_rl = btScalar(m.spring_rest[k]);
  }
  btSoftBody::Config& cfg = b.body->m_cfg;
  cfg.piterations = 1;
  cfg.viterations = 0;
  cfg.diterations = 0;
  cfg.citerations = 0;
  cfg.kDP = btScalar(0.01);
  cfg.collisions = 0;
  b.body->updateConstants();  // link constants from the rest lengths set above
  b.world.addSoftBody(b.body);
}

BulletSoftBodyBaseline::~BulletSoftBodyBaseline() = default;

void BulletSoftBodyBaseline::step(double dt) { impl_->world.stepSimulation(btScalar(dt), 0, btScalar(dt)); }

double BulletSoftBodyBaseline::checksum() const {
  double s = 0;
  const btSoftBody* body = impl_->body;
  for (int n = 0; n < body->m_nodes.size(); ++n) s += body->m_nodes[n].m_x.x() + body->m_nodes[n].m_x.y() + body->m_nodes[n].m_x.z();
  return s;
}

int BulletSoftBodyBaseline::links() const { return impl_->body->m_links.size(); }

#else

bool bullet_available() { return false; }
std::string bullet_description() {
  return "Bullet not found at configure time (install libbullet-dev and re-run cmake): baseline skipped";
}

struct BulletSoftBodyBaseline::Impl {};
BulletSoftBodyBaseline::BulletSoftBodyBaseline(const FaceModel&, const Matrix3X&) {
  throw std::logic_error(bullet_description());
}
BulletSoftBodyBaseline::~BulletSoftBodyBaseline() = default;
void BulletSoftBodyBaseline::step(double) {}
double BulletSoftBodyBaseline::checksum() const { return 0; }
int BulletSoftBodyBaseline::links() const { return 0; }

#endif

}  // namespace physface
