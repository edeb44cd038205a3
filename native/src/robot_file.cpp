// Reader of the robot file of the C++ API (robot_file.hpp; the format: parallel_ctc/hotpath/native/robot_file.py)
// and the robot it describes (read_robot: realtime_data.hpp).
#include "robot_file.hpp"

#include "realtime_data.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace pctc {

namespace {
const char* MAGIC = "parallel_ctc robot file";
}

RobotFile::RobotFile(const std::string& p) : path(p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open robot file '" + p + "' (write it with: parallel-ctc export ROBOT --native FILE)");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  const size_t first = text.find('\n');
  if (first == std::string::npos || text.compare(0, first, MAGIC) != 0)
    throw std::runtime_error("'" + p + "' is not a parallel_ctc robot file (first line '" + std::string(MAGIC) +
                             "' missing; write it with: parallel-ctc export ROBOT --native FILE)");
  size_t pos = first + 1;
  while (pos < text.size()) {
    const size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) throw std::runtime_error("robot file '" + p + "' is truncated (a record header without payload)");
    std::istringstream head(text.substr(pos, eol - pos));
    std::string key;
    char type = 0;
    long long count = -1;
    head >> key >> type >> count;
    if (key.empty() || (type != 's' && type != 'd' && type != 'i') || count < 0)
      throw std::runtime_error("robot file '" + p + "' is damaged: bad record header '" + text.substr(pos, eol - pos) + "'");
    pos = eol + 1;
    FileRecord r;
    r.type = type;
    if (type == 's') {
      if (pos + size_t(count) >= text.size() + 1 || pos + size_t(count) > text.size())
        throw std::runtime_error("robot file '" + p + "' is truncated in record '" + key + "'");
      r.s = text.substr(pos, size_t(count));
      pos += size_t(count) + 1;  // the newline after the payload
    } else {
      size_t end = text.find('\n', pos);
      if (end == std::string::npos) end = text.size();
      const char* c = text.c_str() + pos;
      const char* stop = text.c_str() + end;
      for (long long k = 0; k < count; ++k) {
        char* next = nullptr;
        if (type == 'd') r.d.push_back(std::strtod(c, &next));
        else r.i.push_back(std::strtoll(c, &next, 10));
        if (next == c || next > stop)
          throw std::runtime_error("robot file '" + p + "' is damaged: record '" + key + "' holds fewer than " +
                                   std::to_string(count) + " numbers");
        c = next;
      }
      pos = end + 1;
    }
    rec_[key] = std::move(r);
  }
  if (!has("format")) throw std::runtime_error("robot file '" + p + "' has no format record");
  const long long version = get("format", 'i').i.at(0);
  if (version != 1)
    throw std::runtime_error("robot file '" + p + "' is of format version " + std::to_string(version) +
                             ", this library reads version 1: export it again with this parallel_ctc "
                             "(parallel-ctc export ROBOT --native FILE)");
}

const FileRecord& RobotFile::get(const std::string& key, char type) const {
  auto it = rec_.find(key);
  if (it == rec_.end())
    throw std::runtime_error("robot file '" + path + "' lacks the record '" + key +
                             "' (written by another version? export it again)");
  if (it->second.type != type)
    throw std::runtime_error("robot file '" + path + "': record '" + key + "' has type " + it->second.type +
                             ", expected " + type);
  return it->second;
}

const std::string& RobotFile::str(const std::string& key) const { return get(key, 's').s; }

const std::vector<double>& RobotFile::dbl(const std::string& key, long size) const {
  const auto& d = get(key, 'd').d;
  if (size >= 0 && long(d.size()) != size)
    throw std::runtime_error("robot file '" + path + "': record '" + key + "' has " + std::to_string(d.size()) +
                             " values, expected " + std::to_string(size));
  return d;
}

IVec RobotFile::ints(const std::string& key, long size) const {
  const auto& v = get(key, 'i').i;
  if (size >= 0 && long(v.size()) != size)
    throw std::runtime_error("robot file '" + path + "': record '" + key + "' has " + std::to_string(v.size()) +
                             " values, expected " + std::to_string(size));
  return IVec(v.begin(), v.end());
}

Vec RobotFile::vec(const std::string& key, long size) const {
  const auto& d = dbl(key, size);
  return Eigen::Map<const Vec>(d.data(), Eigen::Index(d.size()));
}

std::vector<IVec> RobotFile::ragged(const std::string& key) const {
  const IVec len = ints(key + ".len");
  const IVec all = ints(key);
  std::vector<IVec> out;
  size_t o = 0;
  for (int l : len) {
    if (l < 0 || o + size_t(l) > all.size())
      throw std::runtime_error("robot file '" + path + "': record '" + key + "' does not match its lengths");
    out.emplace_back(all.begin() + long(o), all.begin() + long(o) + l);
    o += size_t(l);
  }
  if (o != all.size()) throw std::runtime_error("robot file '" + path + "': record '" + key + "' does not match its lengths");
  return out;
}

}  // namespace pctc

#ifndef PCTC_PINOCCHIO_VERSION
#define PCTC_PINOCCHIO_VERSION "unknown"
#endif

namespace parallel_ctc {

namespace {

using pctc::IVec;
using pctc::Vec;

pctc::SpecIn spec_of(const pctc::RobotFile& f) {
  pctc::SpecIn s;
  s.model = f.str("model");
  const IVec dims = f.ints("dims", 5);
  s.n = dims[0], s.m = dims[1], s.nc = dims[2], s.nq = dims[3], s.nv = dims[4];
  s.idx_a = f.ints("idx_a", s.n);
  s.idx_d = f.ints("idx_d", s.m);
  s.idx_x = f.ints("idx_x", s.n);
  s.idx_qa = f.ints("idx_qa", s.n);
  const auto& lea = f.dbl("L_eps_alpha", 3);
  s.L = lea[0], s.eps = lea[1], s.alpha = lea[2];
  const IVec f1 = f.ints("closures.frame1"), f2 = f.ints("closures.frame2", long(f1.size()));
  const IVec fr = f.ints("closures.frame", long(f1.size())), off = f.ints("closures.offset", long(f1.size()));
  const auto rows = f.ragged("closures.rows"), legs = f.ragged("closures.legs");
  if (rows.size() != f1.size() || legs.size() != f1.size())
    throw std::runtime_error("robot file '" + f.path + "': the closure records do not match");
  for (size_t k = 0; k < f1.size(); ++k) {
    pctc::ClosureIn c;
    c.frame1_id = f1[k], c.frame2_id = f2[k], c.frame = fr[k] != 0, c.rows = rows[k], c.leg_joints = legs[k];
    c.offset = off[k];
    s.closures.push_back(c);
  }
  s.row_scale = f.vec("row_scale");
  const IVec flags = f.ints("flags", 4);
  s.point_only = flags[0], s.has_angle_chain = flags[1], s.b_monomial = flags[2], s.has_blocks = flags[3];
  const auto br = f.ragged("kd_blocks.rows"), bc = f.ragged("kd_blocks.cols");
  if (br.size() != bc.size()) throw std::runtime_error("robot file '" + f.path + "': the K_d blocks do not match");
  for (size_t k = 0; k < br.size(); ++k) s.kd_blocks.emplace_back(br[k], bc[k]);
  s.s_a = f.vec("s_a", s.n);
  s.s_x_inv = f.vec("s_x_inv", s.n);
  s.friction = f.vec("friction", s.nv);
  s.damping = f.vec("damping", s.nv);
  s.body_joint_ids = f.ints("body_joint_ids");
  return s;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t e = text.find('\n', pos);
    out.push_back(text.substr(pos, e == std::string::npos ? std::string::npos : e - pos));
    if (e == std::string::npos) break;
    pos = e + 1;
  }
  return out;
}

void read_reference(const pctc::RobotFile& f, int n, Reference& r) {
  r.time = f.dbl("ref.time");
  const long N = long(r.time.size());
  r.q_a = f.dbl("ref.q_a", N * n);
  r.qd_a = f.dbl("ref.qd_a", N * n);
  r.qdd_a = f.dbl("ref.qdd_a", N * n);
  r.xd = f.dbl("ref.xd", N * n);
  r.xdd = f.dbl("ref.xdd", N * n);
}

void read_plant(const pctc::RobotFile& f, RobotData& D) {
  D.plant_model = f.str("plant.model");
  const IVec six = f.ints("plant.six_d");
  const long k = long(six.size());
  const IVec j1 = f.ints("plant.joint1", k), j2 = f.ints("plant.joint2", k), loc = f.ints("plant.local", k);
  const auto& p1 = f.dbl("plant.placement1", 16 * k);
  const auto& p2 = f.dbl("plant.placement2", 16 * k);
  const auto& bg = f.dbl("plant.baumgarte", 2 * k);
  for (long c = 0; c < k; ++c) {
    pctc::ConstraintIn in;
    in.six_d = six[c] != 0, in.joint1 = j1[c], in.joint2 = j2[c], in.local = loc[c] != 0;
    for (int r = 0; r < 4; ++r)
      for (int s = 0; s < 4; ++s) {
        in.placement1(r, s) = p1[16 * c + 4 * r + s];
        in.placement2(r, s) = p2[16 * c + 4 * r + s];
      }
    in.Kp = bg[2 * c], in.Kd = bg[2 * c + 1];
    D.constraints.push_back(in);
  }
  const auto& st = f.dbl("plant.settings", 7);
  pctc::PlantSettings& s = D.plant;
  s.dt = st[0], s.coulomb_velocity = st[1], s.passive_friction = st[2], s.pin_radius = st[3];
  s.closure_stiffness = st[4], s.closure_damping = st[5];
  D.control_period = st[6];
  s.nsub = f.ints("plant.nsub", 1)[0];
  const IVec lr = f.ints("plant.lam_rows", 2 * k);
  for (long c = 0; c < k; ++c) s.lam_rows.emplace_back(lr[2 * c], lr[2 * c + 1]);
  s.leg_passive = f.ragged("plant.leg_passive");
  D.plant_limit = f.dbl("plant.torque_limit");
}

void read_settings(const pctc::RobotFile& f, RobotData& D) {
  const int n = D.n;
  ControllerSettings& c = D.control;
  c.kp = f.dbl("control.kp", n);
  c.kv = f.dbl("control.kv", n);
  c.eta = f.dbl("control.eta", n);
  const auto& ea = f.dbl("control.eps_alpha", 2);
  c.eps = ea[0], c.alpha = ea[1];
  c.torque_limit = f.dbl("plant.torque_limit");
  const IVec keep = f.ints("control.platform_wrench", 4);
  D.keep_platform.assign(keep.begin(), keep.end());
  const auto& e = f.dbl("estimator", 4);
  D.estimator.accept_residual = e[0], D.estimator.tol = e[1], D.estimator.bias_time = e[2];
  D.estimator.band_scale = e[3];
}

void read_experiment(const pctc::RobotFile& f, RobotData& D) {
  const int n = D.n;
  Experiment& x = D.experiment;
  x.q0 = f.dbl("experiment.q0", D.nq);
  x.control_period = f.dbl("experiment.control_period", 1)[0];
  read_reference(f, n, D.reference);
  x.duration = D.reference.time.back();
  D.has_experiment = f.ints("experiment", 1)[0] != 0;
  if (!D.has_experiment) return;
  x.name = f.str("experiment.name");
  x.x_desired = f.dbl("experiment.x_desired", long(D.reference.time.size()) * n);
  const IVec modes = f.ints("experiment.desired_modes");
  x.desired_modes.assign(modes.begin(), modes.end());
  x.target_t = f.dbl("experiment.target_t");
  x.target_x = f.dbl("experiment.target_x", long(x.target_t.size()) * n);
  const auto& tol = f.dbl("experiment.tolerance", 2);
  x.tolerance = tol[0], x.angle_tolerance = tol[1];
}

}  // namespace

std::shared_ptr<RobotData> read_robot(const std::string& path) {
  const pctc::RobotFile f(path);
  const std::string& pin_version = f.str("pinocchio");
  if (pin_version != PCTC_PINOCCHIO_VERSION)
    throw std::runtime_error("robot file '" + path + "' was written with Pinocchio " + pin_version +
                             ", this library links Pinocchio " + PCTC_PINOCCHIO_VERSION +
                             ": export it again with the parallel_ctc of this library");
  auto D = std::make_shared<RobotData>();
  const pctc::SpecIn spec = spec_of(f);
  D->robot = pctc::make_robot(spec);
  D->name = f.str("name");
  D->n = spec.n, D->nq = spec.nq, D->nv = spec.nv;
  D->joints = lines_of(f.str("actuated_joints"));
  if (int(D->joints.size()) != D->n) throw std::runtime_error("robot file '" + path + "': actuated_joints has the wrong size");
  for (int x : f.ints("actuated_is_prismatic", D->n)) D->prismatic.push_back(x != 0);
  for (int x : f.ints("platform_is_rotation", D->n)) D->rotation.push_back(x != 0);
  D->q_ref = f.dbl("q_ref", D->nq);
  D->platform_kind = f.ints("platform.kind");
  D->platform_idx_q = f.ints("platform.idx_q", long(D->platform_kind.size()));
  read_settings(f, *D);
  read_experiment(f, *D);
  read_plant(f, *D);
  return D;
}

}  // namespace parallel_ctc
