// Internal header of the kernels: the robot's Pinocchio model and its precomputed plan.
#pragma once

#include "pch.hpp"

#include <array>
#include <cmath>
#include <limits>

#include "api.hpp"

namespace pctc {

namespace pin = pinocchio;
using CRef = Eigen::Ref<const Eigen::VectorXd>;
// the kernels' scratch: dynamic sizes bounded at compile time, so that the temporaries of a step live on
// the stack, never on the heap (the C++ API's rule: no allocation after construction). make_robot
// refuses a robot with more than MAXD velocity coordinates or closure rows.
constexpr int MAXD = 48;
using MatC = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, MAXD, MAXD>;  // column-major
using VecB = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, MAXD, 1>;
using Mat3B = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, MAXD>;
constexpr double INF = std::numeric_limits<double>::infinity();
constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

struct PinData {
  pin::Data data;
  std::vector<pin::Data::Matrix6x> Jf;  // per closure frame: LOCAL_WORLD_ALIGNED frame Jacobian
  pin::Data::Matrix6x Jtmp;
  explicit PinData(const pin::Model& m) : data(m), Jtmp(6, m.nv) {}
};

struct Robot {
  pin::Model model;
  SpecIn spec;
  // closure plan (hotpath/python/closure.py ClosurePlan)
  IVec frames;  // distinct closure frame ids
  std::vector<IVec> frame_vs;  // per closure frame: the velocity indices of its parent joint's support
  struct Block {
    int a, b, offset, count;
    IVec sel;
    bool rot;
  };
  std::vector<Block> blocks;
  struct RowPlan {
    int a, b, r;
  };
  std::vector<RowPlan> rowplan;
  bool point_only = true;
  bool has_row_scale = false;
  // closed-form left null space of K_d (analysis.null_plan)
  bool has_nplan = false, g2_only = false;
  struct G1 { int i, r0; };
  struct G2 { int i, r0, r1, c; };
  struct G3 { int i, r0, r1, r2, c0, c1; };
  std::vector<G1> g1;
  std::vector<G2> g2;
  std::vector<G3> g3;
  IVec adx;      // [idx_a, idx_d, idx_x]: the columns of K in the order [K_a K_d K_x]
  IVec free_idx[4];
  struct Fric { int i; double fs, fv; };
  // the joint friction of the model (mutable: a user may change model.friction / damping in
  // Python; the Python wrapper re-syncs it, see set_friction)
  mutable std::vector<Fric> fric;
  bool s_a_uniform = true;
  int n = 0, m = 0, nc = 0, nq = 0, nv = 0;
};

// Model::loadFromString (model.cpp: the one unit that includes the serialisation headers)
void load_model(pin::Model& model, const std::string& archive);

// the singular values s (2,) and right singular vectors V (2, 2) of the 2x2 matrix [[a, b], [c, d]]
// in closed form (hotpath/python/small.py svd2: the eigen-decomposition of A^T A; models.cpp)
void svd2(double a, double b, double c, double d, VecB& s, MatC& V);

// out = M x + b with the product written straight into out (an expression M x + b would evaluate M x
// into a heap temporary when M is a dynamic matrix); the same arithmetic
template <typename MM, typename MX, typename MB>
inline void mul_add(VecB& out, const MM& M, const MX& x, const MB& b) {
  out.noalias() = M * x;
  out += b;
}

// helpers shared by the translation units
inline double inf_norm(const Eigen::Ref<const Eigen::VectorXd>& x) {
  double m = 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double a = std::abs(x[i]);
    if (a != a) return NaN;  // NaN propagates (numpy's max)
    if (a > m) m = a;
  }
  return m;
}

// the velocity/configuration helpers that go through the library's instantiations
inline void fk(const Robot& r, pin::Data& d, const CRef& q) { pin::forwardKinematics(r.model, d, q); }
inline void cjj(const Robot& r, pin::Data& d, const CRef& q) { pin::computeJointJacobians(r.model, d, q); }

}  // namespace pctc
