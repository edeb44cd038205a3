// Model transfer (Pinocchio's own serialisation: pin.Model.saveToString() in Python,
// Model::loadFromString here, the same library and archive format) and the per-robot plan.
#include "robot.hpp"

#include <pinocchio/serialization.hpp>

#include <algorithm>
#include <stdexcept>

namespace pctc {

namespace {
int index_of(const IVec& v, int x) {
  return int(std::find(v.begin(), v.end(), x) - v.begin());
}
}  // namespace

void load_model(pin::Model& model, const std::string& archive) { model.loadFromString(archive); }

std::shared_ptr<const Robot> make_robot(const SpecIn& spec) {
  auto r = std::make_shared<Robot>();
  load_model(r->model, spec.model);
  r->spec = spec;
  r->spec.model.clear();  // the archive is not needed any more
  const pin::Model& model = r->model;
  r->n = spec.n;
  r->m = spec.m;
  r->nc = spec.nc;
  r->nq = model.nq;
  r->nv = model.nv;
  if (model.nq != spec.nq || model.nv != spec.nv)
    throw std::invalid_argument("native kernels: the transferred model does not match the robot (nq/nv)");
  if (model.nq > MAXD || model.nv > MAXD || spec.nc > MAXD)
    throw std::length_error("native kernels: at most " + std::to_string(MAXD) + " configuration, velocity "
                            "coordinates and closure rows (nq " + std::to_string(model.nq) + ", nv " +
                            std::to_string(model.nv) + ", nc " + std::to_string(spec.nc) + ")");
  // closure plan
  for (const auto& c : spec.closures)
    for (int f : {c.frame1_id, c.frame2_id})
      if (std::find(r->frames.begin(), r->frames.end(), f) == r->frames.end()) r->frames.push_back(f);
  for (int f : r->frames) {
    IVec vs;
    for (pin::JointIndex j : model.supports[model.frames[f].parentJoint])
      for (int k = 0; k < model.nvs[j]; ++k) vs.push_back(model.idx_vs[j] + k);
    r->frame_vs.push_back(vs);
  }
  for (const auto& c : spec.closures) {
    Robot::Block b;
    b.a = index_of(r->frames, c.frame1_id);
    b.b = index_of(r->frames, c.frame2_id);
    b.offset = c.offset;
    b.count = int(c.rows.size());
    b.sel = c.rows;
    b.rot = c.frame && std::any_of(c.rows.begin(), c.rows.end(), [](int x) { return x >= 3; });
    r->blocks.push_back(b);
    for (int row : c.rows) r->rowplan.push_back({b.a, b.b, row});
  }
  r->point_only = spec.point_only;
  r->has_row_scale = spec.row_scale.size() > 0;
  // null plan
  if (spec.has_blocks) {
    r->has_nplan = true;
    for (size_t i = 0; i < spec.kd_blocks.size(); ++i) {
      const auto& rows = spec.kd_blocks[i].first;
      const auto& cols = spec.kd_blocks[i].second;
      if (rows.size() == 1) r->g1.push_back({int(i), rows[0]});
      else if (rows.size() == 2) r->g2.push_back({int(i), rows[0], rows[1], cols[0]});
      else if (rows.size() == 3) r->g3.push_back({int(i), rows[0], rows[1], rows[2], cols[0], cols[1]});
    }
    r->g2_only = !r->g2.empty() && r->g1.empty() && r->g3.empty();
  }
  r->adx.insert(r->adx.end(), spec.idx_a.begin(), spec.idx_a.end());
  r->adx.insert(r->adx.end(), spec.idx_d.begin(), spec.idx_d.end());
  r->adx.insert(r->adx.end(), spec.idx_x.begin(), spec.idx_x.end());
  auto cat = [](std::initializer_list<const IVec*> parts) {
    IVec out;
    for (auto p : parts) out.insert(out.end(), p->begin(), p->end());
    return out;
  };
  r->free_idx[0] = cat({&spec.idx_d, &spec.idx_x});
  r->free_idx[1] = cat({&spec.idx_a, &spec.idx_d});
  r->free_idx[2] = cat({&spec.idx_d});
  r->free_idx[3] = cat({&spec.idx_a, &spec.idx_d, &spec.idx_x});
  set_friction(*r, spec.friction, spec.damping);
  for (int i = 0; i < spec.n; ++i)
    if (spec.s_a[i] != spec.s_a[0]) r->s_a_uniform = false;
  return r;
}

const SpecIn& robot_spec(const Robot& r) { return r.spec; }

void set_friction(const Robot& r, const CVec& fs, const CVec& fv) {
  r.fric.clear();
  for (int i = 0; i < r.nv; ++i)
    if (fs[i] != 0.0 || fv[i] != 0.0) r.fric.push_back({i, fs[i], fv[i]});
}

Workspace::Workspace(std::shared_ptr<const Robot> r) : robot(std::move(r)) {
  const Robot& R = *robot;
  const int n = R.n, m = R.m, nc = R.nc, nv = R.nv, nq = R.nq;
  pd = std::make_shared<PinData>(R.model);
  pd->Jf.assign(R.frames.size(), pin::Data::Matrix6x::Zero(6, nv));
  q = pin::neutral(R.model);
  phi = Vec::Zero(nc);
  dv = Vec::Zero(nv);
  t_s = Vec::Zero(n);
  sv = Vec::Zero(n);
  V_h = J_inv_h = Mat::Zero(n, n);
  t_1 = Vec::Zero(n);
  gamma = Vec::Zero(nc);
  h = Vec::Zero(nv);
  v = Vec::Zero(nv);
  a0 = Vec::Zero(nv);
  c = Vec::Zero(n);
  cq = Vec::Zero(n);
  f = Vec::Zero(nv);
  lam = Vec::Zero(nc);
  w_b = Vec::Zero(n);
  w_p = Vec::Zero(n);
  tau = Vec::Zero(n);
  a_c = Vec::Zero(nv);
  K = Mat::Zero(nc, nv);
  Kp = Mat::Zero(nc, nv);
  Ka = Mat::Zero(nc, n);
  Kd = Mat::Zero(nc, m);
  Kx = Mat::Zero(nc, n);
  N = Mat::Zero(n, nc);
  A = Mat::Zero(n, n);
  B = Mat::Zero(n, n);
  J_inv = Mat::Zero(n, n);
  Mt = Mat::Zero(nv, nv);
  W = Mat::Zero(nv, n);
  M = Mat::Zero(n, n);
  Mq = Mat::Zero(n, n);
  G = Mat::Zero(n, n);
  E = Mat::Zero(nv, n);
  for (int k = 0; k < n; ++k) E(R.spec.idx_a[k], k) = 1.0;
  Mp = Mat::Zero(n, n);
  cp = Vec::Zero(n);
  s_G = Vec::Zero(n);
  g_G = Vec::Zero(n);
  U_G = Mat::Zero(n, n);
  s_q = Vec::Zero(nq);
  s_qn = Vec::Zero(nq);
}

// (the library instantiates integrate/difference for VectorXd arguments: copies, not Refs)
void integrate(const Robot& r, const CVec& q, const CVec& v, Vec& out) {
  const Vec qq(q), vv(v);
  Vec res(r.nq);
  pin::integrate(r.model, qq, vv, res);
  out = res;
}

void integrate(const Robot& r, const Vec& q, const Vec& v, Vec& out) {
  out.resize(r.nq);
  pin::integrate(r.model, q, v, out);
}

void difference(const Robot& r, const Vec& q0, const Vec& q1, Vec& out) {
  out.resize(r.nv);
  pin::difference(r.model, q0, q1, out);
}

void difference(const Robot& r, const CVec& q0, const CVec& q1, Vec& out) {
  const Vec a(q0), b(q1);
  Vec res(r.nv);
  pin::difference(r.model, a, b, res);
  out = res;
}

}  // namespace pctc
