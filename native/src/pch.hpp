// Precompiled header of the native kernels: the Pinocchio headers every translation unit uses.
// The algorithm calls go to the explicit instantiations of the pin wheel's libpinocchio_default
// (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION, set by the pinocchio::pinocchio_default target):
// their arguments are passed as Eigen::Ref<const VectorXd> so that no algorithm is re-instantiated.
#pragma once
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <Eigen/Dense>
#include <Eigen/SVD>
