// omnictrl::TrackingController: what runs outside the real-time loop
// (parameters, configure, activate, interface names). update is inline in
// the header.

#include "omnictrl/controller.hpp"

#include "omnictrl/parameter_names.hpp"

#include <cstdio>
#include <cstring>
#include <string_view>
#include <utility>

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

// A C message with the C interface's name of a custom robot's or a known
// fault's field (`robot.wheels.radius[1] = 0: ...`) under the parameter's
// (`robot.radius[1] = 0: ...`), as the scenario file spells it.
std::string with_parameter_names(const std::string& message) {
  static constexpr std::pair<std::string_view, std::string_view> kRenamed[] = {
      {"robot.wheels.position", names::robot_position_x},
      {"robot.wheels.direction", names::robot_drive_angle_deg},
      {"robot.wheels.radius", names::robot_radius},
      {"robot.wheels.roller_angle_deg", names::robot_roller_angle_deg},
      {"robot.wheels", "robot"},
      {"faults.wheel.wheel", names::faults_wheel},
      {"faults.wheel.effectiveness", names::faults_wheel_effectiveness},
      {"faults.wheel.start", names::faults_wheel_start},
  };
  for (const auto& [from, to] : kRenamed) {
    if (message.compare(0, from.size(), from) != 0) continue;
    const std::string rest = message.substr(from.size());  // "[1] = 0: ...", " = 2: ...", ": ..."
    if (rest.empty() || rest[0] == '[' || rest[0] == ' ' || rest[0] == ':') return std::string(to) + rest;
  }
  return message;
}

Result not_finite(const std::string& field, double v) {
  return Result::failure(field, field + " = " + number(v) + ": allowed range: finite");
}

// A name of `names` (omnictrl::names::<key>: a name's index is its C code).
template <typename E, std::size_t N>
Result parse(std::string_view name, E& out, const char* field, const std::string_view (&names)[N]) {
  std::string allowed;
  for (std::size_t i = 0; i < N; ++i) {
    if (name == names[i]) {
      out = static_cast<E>(i);
      return Result::success();
    }
    allowed += allowed.empty() ? "" : ", ";
    allowed += "\"" + std::string(names[i]) + "\"";
  }
  return Result::failure(field, std::string(field) + " = \"" + std::string(name) + "\": allowed values: " + allowed);
}

// A value between the wrapper's field and the C field of the same name.
template <typename A, typename B>
void copy_value(A& to, const B& from) {
  to = static_cast<A>(from);
}
template <typename A, typename B, std::size_t N>
void copy_value(A (&to)[N], const std::array<B, N>& from) {
  for (std::size_t i = 0; i < N; ++i) to[i] = from[i];
}
template <typename A, typename B, std::size_t N>
void copy_value(std::array<A, N>& to, const B (&from)[N]) {
  for (std::size_t i = 0; i < N; ++i) to[i] = from[i];
}

}  // namespace

Result parse_robot(std::string_view name, Robot& out) { return parse(name, out, "robot.preset", names::preset); }

Result parse_allocation(std::string_view name, Allocation& out) {
  return parse(name, out, "controller.allocation", names::allocation);
}

Result parse_cross_term(std::string_view name, CrossTerm& out) {
  return parse(name, out, "controller.cross_term", names::cross_term);
}

Result parse_compensation(std::string_view name, Compensation& out) {
  return parse(name, out, "controller.compensation", names::compensation);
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
#define OMNICTRL_TO_C_MODEL(key, reader) copy_value(c.model.key, model.key);
#define OMNICTRL_TO_C(key, reader) copy_value(c.key, key);
  OMNICTRL_MODEL_PARAMETERS(OMNICTRL_TO_C_MODEL)
  OMNICTRL_CONTROLLER_PARAMETERS(OMNICTRL_TO_C)
#undef OMNICTRL_TO_C
#undef OMNICTRL_TO_C_MODEL
  for (std::size_t i = 0; i < kMaxWheels; ++i) {
    const Wheel& w = wheels[i];
    c.wheels[i] = {{w.position[0], w.position[1]}, {w.direction[0], w.direction[1]}, w.radius, w.roller_angle_deg};
  }
  c.robot = static_cast<std::uint32_t>(robot);
  c.n_wheels = n_wheels;
  c.fault_wheel = fault_wheel;
  c.fault_effectiveness = fault_effectiveness;
  c.fault_start = fault_start;
  return c;
}

void Parameters::assign(const omnictrl_params& c) noexcept {
#define OMNICTRL_FROM_C_MODEL(key, reader) copy_value(model.key, c.model.key);
#define OMNICTRL_FROM_C(key, reader) copy_value(key, c.key);
  OMNICTRL_MODEL_PARAMETERS(OMNICTRL_FROM_C_MODEL)
  OMNICTRL_CONTROLLER_PARAMETERS(OMNICTRL_FROM_C)
#undef OMNICTRL_FROM_C
#undef OMNICTRL_FROM_C_MODEL
  for (std::size_t i = 0; i < kMaxWheels; ++i) {
    const omnictrl_wheel& w = c.wheels[i];
    wheels[i] = {{w.position[0], w.position[1]}, {w.direction[0], w.direction[1]}, w.radius, w.roller_angle_deg};
  }
  robot = static_cast<Robot>(c.robot);
  n_wheels = c.n_wheels;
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
    const std::string message = with_parameter_names(err);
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
