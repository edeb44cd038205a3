// nanobind module of the native kernels (no Pinocchio header: this unit compiles in seconds).
// Buffers are exposed as numpy views of the C++ memory; a capsule holding a shared_ptr keeps
// that memory alive as long as any view exists (no reference cycle through Python objects).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "api.hpp"
#include "run.hpp"

namespace nb = nanobind;
using namespace pctc;

namespace {

using Array = nb::ndarray<nb::numpy, double>;

template <typename T>
nb::object owner_of(const std::shared_ptr<T>& p) {
  return nb::capsule(new std::shared_ptr<T>(p), [](void* x) noexcept { delete static_cast<std::shared_ptr<T>*>(x); });
}

Array view(Vec& v, nb::handle owner) {
  size_t shape[1] = {size_t(v.size())};
  return Array(v.data(), 1, shape, owner);
}

Array view(Mat& M, nb::handle owner) {
  size_t shape[2] = {size_t(M.rows()), size_t(M.cols())};
  return Array(M.data(), 2, shape, owner);  // row-major: C-contiguous
}

// the state of the estimator, controller and plant: reading gives a new array (a copy, as the
// Python kernels, whose attributes are new arrays after every call), writing copies into the state
template <typename C>
auto array_getter(Vec C::*member) {
  return [member](const C& obj) { return Vec(obj.*member); };
}

template <typename C>
auto array_setter(Vec C::*member, const char* name) {
  return [member, name](C& obj, const CVec& x) {
    Vec& v = obj.*member;
    if (x.size() != v.size())
      throw nb::value_error((std::string(name) + ": expected " + std::to_string(v.size()) + " values").c_str());
    v = x;
  };
}

struct Core {
  std::shared_ptr<const Robot> robot;
};

nb::dict workspace_views(const std::shared_ptr<Workspace>& ws) {
  nb::object own = owner_of(ws);
  nb::dict d;
#define V(name) d[#name] = view(ws->name, own)
  V(q); V(phi); V(dv); V(t_s); V(sv); V(t_1); V(gamma); V(h); V(v); V(a0); V(c); V(cq); V(f); V(lam);
  V(w_b); V(w_p); V(tau); V(a_c);
  V(K); V(Kp); V(Ka); V(Kd); V(Kx); V(N); V(A); V(B); V(J_inv); V(Mt); V(W); V(M); V(Mq); V(G); V(E);
  V(Mp); V(cp);
#undef V
  return d;
}

nb::tuple analyze_tuple(const AnalyzeOut& o) {
  return nb::make_tuple(o.flags, o.delta, o.rank_loss, o.beta, o.cond_A, o.cond_B, o.cond_J, o.r_closure);
}

}  // namespace

NB_MODULE(_pctc_native, m) {
  m.doc() = "parallel_ctc native hot-path kernels (C++ on Pinocchio's API)";

  nb::class_<ClosureIn>(m, "ClosureIn")
      .def(nb::init<>())
      .def_rw("frame1_id", &ClosureIn::frame1_id)
      .def_rw("frame2_id", &ClosureIn::frame2_id)
      .def_rw("frame", &ClosureIn::frame)
      .def_rw("rows", &ClosureIn::rows)
      .def_rw("leg_joints", &ClosureIn::leg_joints)
      .def_rw("offset", &ClosureIn::offset);

  nb::class_<SpecIn>(m, "SpecIn")
      .def(nb::init<>())
      .def_prop_rw("model", [](const SpecIn& s) { return nb::bytes(s.model.data(), s.model.size()); },
                   [](SpecIn& s, nb::bytes b) { s.model.assign(b.c_str(), b.size()); })
      .def_rw("n", &SpecIn::n)
      .def_rw("m", &SpecIn::m)
      .def_rw("nc", &SpecIn::nc)
      .def_rw("nq", &SpecIn::nq)
      .def_rw("nv", &SpecIn::nv)
      .def_rw("idx_a", &SpecIn::idx_a)
      .def_rw("idx_d", &SpecIn::idx_d)
      .def_rw("idx_x", &SpecIn::idx_x)
      .def_rw("idx_qa", &SpecIn::idx_qa)
      .def_rw("L", &SpecIn::L)
      .def_rw("eps", &SpecIn::eps)
      .def_rw("alpha", &SpecIn::alpha)
      .def_rw("closures", &SpecIn::closures)
      .def_rw("row_scale", &SpecIn::row_scale)
      .def_rw("point_only", &SpecIn::point_only)
      .def_rw("has_angle_chain", &SpecIn::has_angle_chain)
      .def_rw("b_monomial", &SpecIn::b_monomial)
      .def_rw("has_blocks", &SpecIn::has_blocks)
      .def_rw("kd_blocks", &SpecIn::kd_blocks)
      .def_rw("s_a", &SpecIn::s_a)
      .def_rw("s_x_inv", &SpecIn::s_x_inv)
      .def_rw("friction", &SpecIn::friction)
      .def_rw("damping", &SpecIn::damping)
      .def_rw("body_joint_ids", &SpecIn::body_joint_ids);

  nb::class_<Workspace>(m, "Workspace", nb::dynamic_attr());

  nb::class_<Core>(m, "Core")
      .def("__init__", [](Core* c, const SpecIn& s) { new (c) Core{make_robot(s)}; })
      // (ws, views): the views made here hold the C++ shared_ptr, not one through the Python object
      .def("set_friction", [](const Core& c, const CVec& fs, const CVec& fv) { set_friction(*c.robot, fs, fv); })
      .def("workspace", [](const Core& c) {
        auto ws = std::make_shared<Workspace>(c.robot);
        return std::make_pair(ws, workspace_views(ws));
      });

  // ------------------------------------------------------------------ kernels (ws first)
  m.def("closure", [](Workspace& ws, const CVec& q, bool jac) { return closure(ws, q, jac); });
  m.def("closure_error_scaled", [](const Workspace& ws, double r) { return closure_error_scaled(ws, r); });
  m.def("solve_closure", [](Workspace& ws, const CVec& q0, int free, double tol, int max_iter, double max_step,
                            bool jac) { return solve_closure(ws, q0, free, tol, max_iter, max_step, jac); });
  m.def("least_squares_closure", [](Workspace& ws, const CVec& q0, int free, int max_iter, double tol) {
    return least_squares_closure(ws, q0, free, max_iter, tol);
  }, nb::arg("ws"), nb::arg("q0"), nb::arg("free"), nb::arg("max_iter") = 40, nb::arg("tol") = 1e-14);
  m.def("analyze", [](Workspace& ws, const CVec& q, double closure_tol, bool use_K, std::optional<Mat> N, bool conds) {
    return analyze_tuple(analyze(ws, q, closure_tol, use_K, N ? &*N : nullptr, conds));
  }, nb::arg("ws"), nb::arg("q"), nb::arg("closure_tol"), nb::arg("use_K"), nb::arg("N") = nb::none(),
     nb::arg("conds") = true);
  // the small dense kernels of small.hpp, for the tests (tests/test_native_small.py)
  m.def("small_svd", [](const Mat& M) {
    Vec s;
    Mat V;
    small_svd(M, s, V);
    return nb::make_tuple(s, V);
  });
  m.def("small_lu_solve", [](const Mat& A, const Mat& B) {
    Mat X;
    const bool ok = small_lu_solve(A, B, X);
    return nb::make_tuple(ok, X);
  });
  m.def("coordinate_weakness", [](Workspace& ws, const CVec& q) { return coordinate_weakness(ws, q); });
  m.def("closure_drift", [](Workspace& ws, const CVec& q, const CVec& v) { closure_drift(ws, q, v); });
  m.def("tree_terms", [](Workspace& ws, const CVec& q, const CVec& v) { tree_terms(ws, q, v); });
  m.def("general_model", [](Workspace& ws, nb::handle /*v*/) { return general_model(ws); });
  m.def("simplified_model", [](Workspace& ws, const CVec& xdd, bool platform) { simplified_model(ws, xdd, platform); },
        nb::arg("ws"), nb::arg("xdd"), nb::arg("platform") = false);
  m.def("platform_pinv", [](Workspace& ws, const CVec& y, double delta, double eps, double alpha, bool reuse) {
    Vec out;
    platform_pinv(ws, y, delta, eps, alpha, reuse, out);
    return out;
  }, nb::arg("ws"), nb::arg("y"), nb::arg("delta"), nb::arg("eps"), nb::arg("alpha"), nb::arg("reuse") = false);
  m.def("projector_G", [](Workspace& ws, double delta, double eps, double alpha) {
    return projector_G(ws, delta, eps, alpha);
  });
  m.def("wrenches", [](Workspace& ws, const CVec& q, const CVec& v, const CVec& a) { wrenches(ws, q, v, a); });
  m.def("inverse_dynamics", [](Workspace& ws, const CVec& q, const CVec& v, const CVec& a) {
    return inverse_dynamics(ws, q, v, a);
  });
  m.def("transition", &transition);
  m.def("integrate", [](const Workspace& ws, const CVec& q, const CVec& v) {
    Vec out;
    integrate(*ws.robot, q, v, out);
    return out;
  });

  // ------------------------------------------------------------------ estimator
  // objects are made by factories (C++-owned through shared_ptr): the views' capsules then hold
  // C++ references only, and the Python objects holding the views form no reference cycle
  nb::class_<Estimator>(m, "Estimator", nb::dynamic_attr())
      .def("reset", [](Estimator& e, const CVec& q0, std::optional<Vec> v0) { e.reset(q0, v0); },
           nb::arg("q0"), nb::arg("v0") = nb::none())
      .def("estimate", &Estimator::estimate, nb::arg("q_a"), nb::arg("qd_a"), nb::arg("xd_des"),
           nb::arg("t") = nb::none())
      .def_prop_rw("q_track", array_getter(&Estimator::q_track), array_setter(&Estimator::q_track, "q_track"))
      .def_prop_rw("v_track", array_getter(&Estimator::v_track), array_setter(&Estimator::v_track, "v_track"))
      .def_prop_rw("q", array_getter(&Estimator::q), array_setter(&Estimator::q, "q"))
      .def_prop_rw("v", array_getter(&Estimator::v), array_setter(&Estimator::v, "v"))
      .def_prop_rw("bias", array_getter(&Estimator::bias), array_setter(&Estimator::bias, "bias"))
      .def_rw("t_last", &Estimator::t_last)
      .def_ro("observed", &Estimator::observed)
      .def_ro("residual", &Estimator::residual)
      .def_ro("assembly_mode", &Estimator::assembly_mode)
      .def_ro("flags", &Estimator::flags)
      .def_ro("delta", &Estimator::delta)
      .def_ro("beta", &Estimator::beta)
      .def_ro("rank_loss", &Estimator::rank_loss)
      .def_prop_ro("conds", [](const Estimator& e) { return std::make_tuple(e.cond_A, e.cond_B, e.cond_J); })
#define SETTING(name)                                                                       \
  def_prop_rw(#name, [](const Estimator& e) { return e.p.name; },                          \
              [](Estimator& e, decltype(EstimatorParams::name) x) { e.p.name = x; })
      .SETTING(attenuate)
      .SETTING(eps)
      .SETTING(alpha)
      .SETTING(tol)
      .SETTING(accept_residual)
      .SETTING(bias_time)
      .SETTING(band_scale);
#undef SETTING
  // (object, views): views of the state buffers made once (creating an array through nanobind
  // costs ~1.5 us; the Python wrappers copy from these views with numpy instead, ~0.3 us)
  m.def("make_estimator", [](std::shared_ptr<Workspace> ws, double eps, double alpha, bool attenuate,
                             double accept_residual, double tol, double bias_time, double band_scale) {
    auto e = std::make_shared<Estimator>(std::move(ws), EstimatorParams{eps, alpha, attenuate, accept_residual, tol,
                                                                        bias_time, band_scale});
    nb::object own = owner_of(e);
    nb::dict d;
    d["q"] = view(e->q, own);
    d["v"] = view(e->v, own);
    d["q_track"] = view(e->q_track, own);
    d["v_track"] = view(e->v_track, own);
    d["bias"] = view(e->bias, own);
    return std::make_pair(e, d);
  });

  // ------------------------------------------------------------------ controller
  nb::class_<Controller>(m, "Controller", nb::dynamic_attr())
      .def("reset", [](Controller& c, const CVec& q0, std::optional<Vec> v0) { c.reset(q0, v0); },
           nb::arg("q0"), nb::arg("v0") = nb::none())
      .def("step", &Controller::step)
      .def("reference_at", [](Controller& c, double t) {
        c.reference_at(t);
        return std::make_tuple(c.q_d, c.qd_d, c.qdd_d, c.xd_d, c.xdd_d);
      })
      .def_prop_ro("tau", array_getter(&Controller::tau))
      .def_prop_ro("u", array_getter(&Controller::u))
      .def_prop_ro("e", array_getter(&Controller::e))
      .def_prop_ro("q_d", array_getter(&Controller::q_d))
      .def_prop_ro("qd_d", array_getter(&Controller::qd_d))
      .def_ro("law", &Controller::law)
      .def_ro("sigma", &Controller::sigma)
      .def_ro("delta", &Controller::delta)
      .def_ro("uses_simplified", &Controller::uses_simplified)
      .def_ro("uses_G", &Controller::uses_G)
      .def_ro("uses_eta", &Controller::uses_eta)
      .def_ro("keep_platform", &Controller::keep_platform);
  m.def("make_controller", [](std::shared_ptr<Estimator> est, int law, const CVec& kp, const CVec& kv, double eps,
                              double alpha, const CVec& eta, const CVec& time, const CMat& q_a, const CMat& qd_a,
                              const CMat& qdd_a, const CMat& xd, const CMat& xdd, bool keep_platform) {
    auto c = std::make_shared<Controller>(std::move(est), law, kp, kv, eps, alpha, eta, time, q_a, qd_a, qdd_a, xd,
                                          xdd);
    c->keep_platform = keep_platform && c->uses_simplified;
    nb::object own = owner_of(c);
    nb::dict d;
    d["tau"] = view(c->tau, own);
    d["u"] = view(c->u, own);
    d["e"] = view(c->e, own);
    d["q_d"] = view(c->q_d, own);
    d["qd_d"] = view(c->qd_d, own);
    return std::make_pair(c, d);
  }, nb::arg("est"), nb::arg("law"), nb::arg("kp"), nb::arg("kv"), nb::arg("eps"), nb::arg("alpha"), nb::arg("eta"),
     nb::arg("time"), nb::arg("q_a"), nb::arg("qd_a"), nb::arg("qdd_a"), nb::arg("xd"), nb::arg("xdd"),
     nb::arg("keep_platform") = false);

  // ------------------------------------------------------------------ plant
  nb::class_<ConstraintIn>(m, "ConstraintIn")
      .def(nb::init<>())
      .def_rw("six_d", &ConstraintIn::six_d)
      .def_rw("joint1", &ConstraintIn::joint1)
      .def_rw("joint2", &ConstraintIn::joint2)
      .def_rw("placement1", &ConstraintIn::placement1)
      .def_rw("placement2", &ConstraintIn::placement2)
      .def_rw("local", &ConstraintIn::local)
      .def_rw("Kp", &ConstraintIn::Kp)
      .def_rw("Kd", &ConstraintIn::Kd);
  nb::class_<PlantSettings>(m, "PlantSettings")
      .def(nb::init<>())
      .def_rw("dt", &PlantSettings::dt)
      .def_rw("nsub", &PlantSettings::nsub)
      .def_rw("coulomb_velocity", &PlantSettings::coulomb_velocity)
      .def_rw("passive_friction", &PlantSettings::passive_friction)
      .def_rw("pin_radius", &PlantSettings::pin_radius)
      .def_rw("closure_stiffness", &PlantSettings::closure_stiffness)
      .def_rw("closure_damping", &PlantSettings::closure_damping)
      .def_rw("lam_rows", &PlantSettings::lam_rows)
      .def_rw("leg_passive", &PlantSettings::leg_passive);
  nb::class_<Plant>(m, "Plant", nb::dynamic_attr())
      .def("reset", [](Plant& p, const CVec& q0, std::optional<Vec> v0) { p.reset(q0, v0); },
           nb::arg("q0"), nb::arg("v0") = nb::none())
      .def("period", &Plant::period)
      .def_prop_rw("q", array_getter(&Plant::q), array_setter(&Plant::q, "plant q"))
      .def_prop_rw("v", array_getter(&Plant::v), array_setter(&Plant::v, "plant v"))
      .def_prop_ro("lam", array_getter(&Plant::lam))
      .def_ro("t", &Plant::t)
      .def_ro("max_residual", &Plant::max_residual);
  m.def("make_plant", [](const Core& core, nb::bytes model, const std::vector<ConstraintIn>& cms,
                         const PlantSettings& s) {
    auto p = std::make_shared<Plant>(core.robot, std::string(model.c_str(), model.size()), cms, s);
    nb::object own = owner_of(p);
    nb::dict d;
    d["q"] = view(p->q, own);
    d["v"] = view(p->v, own);
    d["lam"] = view(p->lam, own);
    return std::make_pair(p, d);
  });

  // ------------------------------------------------------------------ a run of periods
  m.def("run_periods", [](Controller& c, Plant& p, double dtc, int k0, int k1, std::optional<Vec> limit,
                          bool last_is_final) {
    auto log = std::make_shared<RunLog>();
    const Vec lim = limit ? *limit : Vec();
    std::tuple<int, int, int> out;
    {
      nb::gil_scoped_release released;  // no Python object is touched in the loop: other threads may run
      out = run_periods(c, p, dtc, k0, k1, lim, last_is_final, *log);
    }
    const int rows = std::get<0>(out);
    nb::object own = owner_of(log);
    nb::dict d;
    auto rows_of = [&](Mat& M) {
      size_t shape[2] = {size_t(rows), size_t(M.cols())};
      return Array(M.data(), 2, shape, own);
    };
    auto head_of = [&](Vec& v) {
      size_t shape[1] = {size_t(rows)};
      return Array(v.data(), 1, shape, own);
    };
    auto ints_of = [&](Eigen::VectorXi& v) {
      size_t shape[1] = {size_t(rows)};
      return nb::ndarray<nb::numpy, int>(v.data(), 1, shape, own);
    };
#define M_(name) d[#name] = rows_of(log->name)
#define V_(name) d[#name] = head_of(log->name)
    M_(q); M_(q_a); M_(qd_a); M_(q_a_d); M_(qd_a_d); M_(tau_c); M_(tau_a); M_(q_est); M_(lam);
    V_(sigma); V_(delta_est); V_(est_res); V_(res);
#undef M_
#undef V_
    d["mode_est"] = ints_of(log->mode_est);
    d["sat"] = ints_of(log->sat);
    return nb::make_tuple(rows, std::get<1>(out), std::get<2>(out), d);
  }, nb::arg("controller"), nb::arg("plant"), nb::arg("dtc"), nb::arg("k0"), nb::arg("k1"),
     nb::arg("limit") = nb::none(), nb::arg("last_is_final") = true);
}
