// The loaded robot file of the C++ API (private to the library): what Robot::load keeps, read from
// the file's records by read_robot (robot_file.cpp); realtime.cpp builds the objects from it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "api.hpp"
#include "parallel_ctc/realtime.hpp"

namespace parallel_ctc {

struct RobotData {
  std::shared_ptr<const pctc::Robot> robot;
  std::string name;
  int n = 0, nq = 0, nv = 0;
  std::vector<std::string> joints;
  std::vector<bool> prismatic, rotation;
  std::vector<double> q_ref;
  ControllerSettings control;
  std::vector<int> keep_platform;  // per law
  EstimatorSettings estimator;
  bool has_experiment = false;
  Experiment experiment;
  Reference reference;
  pctc::IVec platform_kind, platform_idx_q;
  // the plant
  std::string plant_model;
  std::vector<pctc::ConstraintIn> constraints;
  pctc::PlantSettings plant;
  double control_period = 1e-3;
  std::vector<double> plant_limit;
};

// the robot file at path (throws std::runtime_error naming the file and the record, or another
// version of the format or of Pinocchio)
std::shared_ptr<RobotData> read_robot(const std::string& path);

}  // namespace parallel_ctc
