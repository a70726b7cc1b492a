// omnictrl::TrackingController: what runs outside the real-time loop
// (parameters, configure, activate, interface names). update is inline in
// the header.

#include "omnictrl/controller.hpp"

#include <cstdio>
#include <cstring>
#include <initializer_list>

namespace omnictrl {

namespace {

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string indexed(const char* field, std::size_t i) { return std::string(field) + "[" + std::to_string(i) + "]"; }

// The field a C message names: its text up to " = " or ":", whichever comes
// first (`controller.b1[1] = 0: allowed range: ...`, `robot: allowed values: ...`).
std::string field_of(const std::string& message) {
  const std::size_t eq = message.find(" = ");
  const std::size_t colon = message.find(':');
  const std::size_t end = eq < colon ? eq : colon;
  return end == std::string::npos ? message : message.substr(0, end);
}

Result not_finite(const std::string& field, double v) {
  return Result::failure(field, field + " = " + number(v) + ": allowed range: finite");
}

template <typename E>
Result parse(std::string_view name, E& out, const char* field,
             std::initializer_list<std::pair<std::string_view, E>> names) {
  std::string allowed;
  for (const auto& [n, e] : names) {
    if (name == n) {
      out = e;
      return Result::success();
    }
    allowed += allowed.empty() ? "" : ", ";
    allowed += "\"" + std::string(n) + "\"";
  }
  return Result::failure(field, std::string(field) + " = \"" + std::string(name) + "\": allowed values: " + allowed);
}

}  // namespace

Result parse_robot(std::string_view name, Robot& out) {
  return parse(name, out, "robot.preset",
               {{"kiwi", Robot::kKiwi}, {"omni4", Robot::kOmni4}, {"mecanum4", Robot::kMecanum4},
                {"custom", Robot::kCustom}});
}

Result parse_allocation(std::string_view name, Allocation& out) {
  return parse(name, out, "controller.allocation", {{"clip", Allocation::kClip}, {"optimal", Allocation::kOptimal}});
}

Result parse_cross_term(std::string_view name, CrossTerm& out) {
  return parse(name, out, "controller.cross_term",
               {{"non_singular", CrossTerm::kNonSingular}, {"paper", CrossTerm::kPaper}});
}

Result parse_compensation(std::string_view name, Compensation& out) {
  return parse(name, out, "controller.compensation",
               {{"eq7", Compensation::kEq7}, {"eq21", Compensation::kEq21}, {"off", Compensation::kOff}});
}

Parameters Parameters::paper() {
  omnictrl_params c;
  omnictrl_params_paper(&c);
  Parameters p;
  p.assign(c);
  return p;
}

Parameters Parameters::preset(Robot robot) {
  Parameters p = paper();
  p.robot = robot;
  p.n_wheels = (robot == Robot::kOmni4 || robot == Robot::kMecanum4) ? 4 : 3;
  return p;
}

omnictrl_params Parameters::to_c() const noexcept {
  omnictrl_params c;
  std::memset(&c, 0, sizeof c);
  c.model = {model.m, model.L, model.r, model.Iv, model.Iw, model.c, model.n};
  for (std::size_t i = 0; i < 3; ++i) {
    c.k1[i] = k1[i];
    c.k2[i] = k2[i];
    c.b1[i] = b1[i];
    c.b2[i] = b2[i];
    c.L1[i] = L1[i];
    c.L2[i] = L2[i];
  }
  c.r1 = r1;
  c.r2 = r2;
  c.rho = rho;
  c.rho_w = rho_w;
  c.rbf_nodes = rbf_nodes;
  c.rbf_centre_lo = rbf_centre_lo;
  c.rbf_centre_hi = rbf_centre_hi;
  c.rbf_width = rbf_width;
  for (std::size_t i = 0; i < kMaxWheels; ++i) {
    c.tau_min[i] = tau_min[i];
    c.tau_max[i] = tau_max[i];
    const Wheel& w = wheels[i];
    c.wheels[i] = {{w.position[0], w.position[1]}, {w.direction[0], w.direction[1]}, w.radius, w.roller_angle_deg};
  }
  c.cross_term = static_cast<std::uint32_t>(cross_term);
  c.cross_eps = cross_eps;
  c.compensation = static_cast<std::uint32_t>(compensation);
  c.barrier_clip = barrier_clip;
  c.robot = static_cast<std::uint32_t>(robot);
  c.n_wheels = n_wheels;
  c.allocation = static_cast<std::uint32_t>(allocation);
  c.allocation_regularisation = allocation_regularisation;
  c.allocation_max_iterations = allocation_max_iterations;
  c.fault_wheel = fault_wheel;
  c.fault_effectiveness = fault_effectiveness;
  c.fault_start = fault_start;
  return c;
}

void Parameters::assign(const omnictrl_params& c) noexcept {
  model = {c.model.m, c.model.L, c.model.r, c.model.Iv, c.model.Iw, c.model.c, c.model.n};
  for (std::size_t i = 0; i < 3; ++i) {
    k1[i] = c.k1[i];
    k2[i] = c.k2[i];
    b1[i] = c.b1[i];
    b2[i] = c.b2[i];
    L1[i] = c.L1[i];
    L2[i] = c.L2[i];
  }
  r1 = c.r1;
  r2 = c.r2;
  rho = c.rho;
  rho_w = c.rho_w;
  rbf_nodes = c.rbf_nodes;
  rbf_centre_lo = c.rbf_centre_lo;
  rbf_centre_hi = c.rbf_centre_hi;
  rbf_width = c.rbf_width;
  for (std::size_t i = 0; i < kMaxWheels; ++i) {
    tau_min[i] = c.tau_min[i];
    tau_max[i] = c.tau_max[i];
    const omnictrl_wheel& w = c.wheels[i];
    wheels[i] = {{w.position[0], w.position[1]}, {w.direction[0], w.direction[1]}, w.radius, w.roller_angle_deg};
  }
  cross_term = static_cast<CrossTerm>(c.cross_term);
  cross_eps = c.cross_eps;
  compensation = static_cast<Compensation>(c.compensation);
  barrier_clip = c.barrier_clip;
  robot = static_cast<Robot>(c.robot);
  n_wheels = c.n_wheels;
  allocation = static_cast<Allocation>(c.allocation);
  allocation_regularisation = c.allocation_regularisation;
  allocation_max_iterations = c.allocation_max_iterations;
  fault_wheel = c.fault_wheel;
  fault_effectiveness = c.fault_effectiveness;
  fault_start = c.fault_start;
}

Result TrackingController::configure(const Parameters& p) {
  if (lifecycle_ == Lifecycle::kActive) {
    return Result::failure("lifecycle", "lifecycle: configure while active; deactivate first");
  }
  cleanup();
  if (!(std::isfinite(p.dt) && p.dt > 0.0)) {
    return Result::failure("dt", "dt = " + number(p.dt) + ": allowed range: > 0 and finite");
  }
  const omnictrl_params c = p.to_c();
  char err[512] = {0};
  if (omnictrl_controller_init(&ctrl_, &c, err, sizeof err) != 0) {
    const std::string message(err);
    return Result::failure(field_of(message), message);
  }
  // The C interface has checked n_wheels against the robot: the joints must match it.
  if (p.joints.size() != p.n_wheels) {
    return Result::failure("joints", "joints: " + std::to_string(p.joints.size()) + " names given for robot.n_wheels = " +
                                         std::to_string(p.n_wheels));
  }
  for (std::size_t i = 0; i < p.joints.size(); ++i) {
    if (p.joints[i].empty()) return Result::failure(indexed("joints", i), indexed("joints", i) + ": empty name");
    for (std::size_t j = 0; j < i; ++j) {
      if (p.joints[i] == p.joints[j]) {
        return Result::failure(indexed("joints", i), indexed("joints", i) + " = \"" + p.joints[i] +
                                                         "\": the name of " + indexed("joints", j) + " again");
      }
    }
  }
  if (p.odometry_prefix.empty()) return Result::failure("odometry_prefix", "odometry_prefix: empty name");

  n_wheels_ = p.n_wheels;
  for (std::size_t i = 0; i < kMaxWheels; ++i) {
    tau_min_[i] = i < n_wheels_ ? p.tau_min[i] : 0.0;
    tau_max_[i] = i < n_wheels_ ? p.tau_max[i] : 0.0;
  }
  dt_ = p.dt;
  use_measured_period_ = p.use_measured_period;
  params_ = p;
  lifecycle_ = Lifecycle::kInactive;
  return Result::success();
}

Result TrackingController::activate(const Vec3& pose, const Vec3& velocity, const Reference& ref, double time) {
  if (lifecycle_ != Lifecycle::kInactive) {
    return Result::failure("lifecycle", lifecycle_ == Lifecycle::kActive
                                            ? "lifecycle: activate while active"
                                            : "lifecycle: activate before a successful configure");
  }
  if (!std::isfinite(time)) return not_finite("time", time);
  for (std::size_t i = 0; i < 3; ++i) {
    if (!std::isfinite(pose[i])) return not_finite(indexed("initial.q", i), pose[i]);
    if (!std::isfinite(velocity[i])) return not_finite(indexed("initial.V", i), velocity[i]);
    if (!std::isfinite(ref.q[i])) return not_finite(indexed("reference.q", i), ref.q[i]);
    if (!std::isfinite(ref.q_dot[i])) return not_finite(indexed("reference.q_dot", i), ref.q_dot[i]);
  }
  for (std::size_t i = 0; i < 3; ++i) {
    // e1 = q - q_r - beta1 (11), beta1 = 0 at the start.
    const double e1 = pose[i] - ref.q[i];
    if (!(std::fabs(e1) < params_.b1[i])) {
      const std::string field = indexed("initial.q", i);
      return Result::failure(field, field + ": initial e1[" + std::to_string(i) + "] = " + number(e1) +
                                        " lies outside the barrier bound (allowed range: |e1| < " +
                                        number(params_.b1[i]) + "); start the reference at the robot");
    }
  }
  omnictrl_state_init(&ctrl_, &state_, pose.data(), velocity.data(), ref.q.data(), ref.q_dot.data());
  t0_ = time;
  lifecycle_ = Lifecycle::kActive;
  return Result::success();
}

std::vector<std::string> TrackingController::command_interface_names() const {
  std::vector<std::string> names;
  if (lifecycle_ == Lifecycle::kUnconfigured) return names;
  for (std::size_t i = 0; i < n_wheels_; ++i) names.push_back(params_.joints[i] + "/effort");
  return names;
}

std::vector<std::string> TrackingController::state_interface_names() const {
  std::vector<std::string> names;
  if (lifecycle_ == Lifecycle::kUnconfigured) return names;
  for (const std::string_view s : kOdometryInterfaces) names.push_back(params_.odometry_prefix + "/" + std::string(s));
  return names;
}

}  // namespace omnictrl
