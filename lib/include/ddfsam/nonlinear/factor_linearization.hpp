// Writes one factor's linearization (whitened Jacobian blocks and b = -residual) into a
// LinearSystem, and evaluates its cost. Shared by every problem built from the same factors
// (the local map, the host's naive multi-robot solve), so there is one copy of this arithmetic.
#pragma once

#include "ddfsam/core/status.hpp"
#include "ddfsam/factors/bearing_range.hpp"
#include "ddfsam/factors/pose_factors.hpp"
#include "ddfsam/factors/robust.hpp"
#include "ddfsam/geometry/pose2.hpp"
#include "ddfsam/linear/linear_system.hpp"

namespace ddfsam::nonlinear {

// Each add* function also adds the factor's cost to *cost when `cost` is given: the same
// arithmetic as the factor's cost evaluation alone (bitwise the same value unless the compiler
// contracts multiply-adds differently in the two), so an optimizer can take the cost at a point
// from the linearization it needs there anyway.

Status addPriorPose2(linear::LinearSystem& system, linear::VarIndex pose_var, const factors::PriorPose2& factor,
                     const geometry::Pose2& pose, Scalar* cost = nullptr);

Status addBetweenPose2(linear::LinearSystem& system, linear::VarIndex from_var, linear::VarIndex to_var,
                       const factors::BetweenPose2& factor, const geometry::Pose2& from, const geometry::Pose2& to,
                       Scalar* cost = nullptr);

/// Rows scaled by sqrt(w) of the robust kernel at this residual (iteratively reweighted).
Status addBearingRange(linear::LinearSystem& system, linear::VarIndex pose_var, linear::VarIndex landmark_var,
                       const factors::BearingRange& factor, const factors::RobustKernel& robust,
                       const geometry::Pose2& pose, const geometry::Point2& landmark, Scalar* cost = nullptr);

/// The factor's contribution to the cost (1/2 ||r||^2, or rho(||r||) with a robust kernel);
/// NaN if the geometry is degenerate (the optimizer then rejects the step).
Scalar bearingRangeCost(const factors::BearingRange& factor, const factors::RobustKernel& robust,
                        const geometry::Pose2& pose, const geometry::Point2& landmark);

}  // namespace ddfsam::nonlinear
