// omnictrl: a C++17 wrapper of the C interface (omnictrl.h), shaped like a
// ros2_control controller but free of ROS.
//
// omnictrl::TrackingController has the lifecycle of a
// controller_interface::ControllerInterface:
//
//   configure(parameters)              on_configure: validates, builds the controller
//   activate(pose, velocity, ref, t)   on_activate: initialises the controller's state
//   update(time, period, state, ref)   update: one control period, wheel efforts out
//   deactivate()                       on_deactivate: efforts go to zero
//   cleanup()                          on_cleanup: back to unconfigured
//
// configure and activate run outside the real-time loop and may allocate
// (their results carry strings). update is noexcept and allocates nothing:
// the controller and its state live inside the object (fixed-size storage of
// the C interface, about 11 KB: keep the object in static storage or inside
// the ROS controller, not on a small stack), and the command it returns is a
// fixed-size value. update never returns a non-finite effort; inactive, it
// returns zero efforts.
//
// Units are SI. Vectors are over (x, y, theta); per-wheel arrays have
// kMaxWheels entries of which the first n_wheels are used (wheel i + 1 at
// index i), zero past them.

#ifndef OMNICTRL_CONTROLLER_HPP
#define OMNICTRL_CONTROLLER_HPP

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "omnictrl.h"
#include "omnictrl/parameter_names.hpp"

namespace omnictrl {

/// Most wheels a robot can have.
inline constexpr std::size_t kMaxWheels = OMNICTRL_MAX_WHEELS;

using Vec3 = std::array<double, 3>;
using WheelArray = std::array<double, kMaxWheels>;

/// The robot: a preset (sized by Model::L and Model::r) or wheels one by one.
enum class Robot : std::uint32_t {
  kKiwi = OMNICTRL_ROBOT_KIWI,          ///< the paper's three omni wheels (3 wheels)
  kOmni4 = OMNICTRL_ROBOT_OMNI4,        ///< four omni wheels at 45, 135, 225, 315 degrees
  kMecanum4 = OMNICTRL_ROBOT_MECANUM4,  ///< four mecanum wheels FL, FR, RL, RR
  kCustom = OMNICTRL_ROBOT_CUSTOM,      ///< the first n_wheels entries of Parameters::wheels
};

/// How the wheels share the body-frame demand.
enum class Allocation : std::uint32_t {
  kClip = OMNICTRL_ALLOCATION_CLIP,        ///< right inverse of B, then each wheel clipped (the paper's)
  kOptimal = OMNICTRL_ALLOCATION_OPTIMAL,  ///< box-constrained least squares
};

/// The cross term of (25).
enum class CrossTerm : std::uint32_t {
  kNonSingular = 0,  ///< the corrected, non-singular form (default)
  kPaper = 1,        ///< the paper's literal form (regularised by cross_eps)
};

/// The saturation compensation of the auxiliary system.
enum class Compensation : std::uint32_t {
  kEq7 = 0,   ///< eq. (7) (default)
  kEq21 = 1,  ///< eq. (21)
  kOff = 2,   ///< none
};

/// The enum of each choice parameter, by its key: the type of its field in
/// Parameters (the reader `choice` of parameter_names.hpp).
namespace choice {
using allocation = Allocation;
using cross_term = CrossTerm;
using compensation = Compensation;
}  // namespace choice

// The C++ type of a field of each reader of parameter_names.hpp's lists, and
// the field itself, zero by default (a choice its first name; paper() holds
// the core's values). Undefined again after Parameters.
#define OMNICTRL_TYPE_number(key) double
#define OMNICTRL_TYPE_count(key) std::uint32_t
#define OMNICTRL_TYPE_flag(key) bool
#define OMNICTRL_TYPE_axes(key) Vec3
#define OMNICTRL_TYPE_wheels(key) WheelArray
#define OMNICTRL_TYPE_range(key) std::array<double, 2>
#define OMNICTRL_TYPE_choice(key) choice::key
#define OMNICTRL_FIELD(key, reader) OMNICTRL_TYPE_##reader(key) key{};

/// One wheel of a custom robot (body frame: x forward, y left).
struct Wheel {
  std::array<double, 2> position{};   ///< contact point from the centre of mass, m
  std::array<double, 2> direction{};  ///< drive direction (a positive wheel speed moves the chassis along it)
  double radius = 0.0;                ///< m, > 0
  double roller_angle_deg = 0.0;      ///< rollers' axles from `direction`, degrees (0 omni, +-45 mecanum)
};

/// The controller's nominal model: one field per key of the scenario file's
/// [model] the C interface carries, declared from OMNICTRL_MODEL_PARAMETERS
/// (parameter_names.hpp, where each one's description and unit are).
struct Model {
  OMNICTRL_MODEL_PARAMETERS(OMNICTRL_FIELD)
};

/// Everything a user sets (from ROS parameters): the robot and its wheel
/// joints, torque limits, the gains the C interface exposes, the allocation,
/// a known wheel fault and the control period. Errors name the parameter as
/// load_parameters reads it, the scenario file's name (`controller.b1[1]`,
/// `robot.radius[1]`, `model.m`, `faults.wheel_effectiveness`; and
/// `robot.n_wheels`), and the wrapper's own fields as `joints`, `joints[i]`,
/// `dt`, `odometry_prefix`. The fields of
/// the model and the controller carry the scenario file's names (those of
/// the C struct) and are declared from the lists generated into
/// parameter_names.hpp (OMNICTRL_MODEL_PARAMETERS,
/// OMNICTRL_CONTROLLER_PARAMETERS), which give each one's type (its reader),
/// description, unit and allowed values; to_c, assign and load_parameters go
/// through the same lists.
struct Parameters {
  /// Wheel joint names, one per wheel in wheel order (their `/effort`
  /// command interfaces are claimed). No default: a robot's names are its own.
  std::vector<std::string> joints;
  /// Prefix of the six odometry state interfaces (see state_interface_names).
  std::string odometry_prefix = "odometry";

  Robot robot = Robot::kKiwi;
  /// Number of wheels: 3 for the kiwi, 4 for omni4 and mecanum4, 3..8 custom.
  std::uint32_t n_wheels = 3;
  /// A custom robot's wheels (first n_wheels; not read for a preset).
  std::array<Wheel, kMaxWheels> wheels{};
  Model model{};

  /// The controller's gains, bounds and options: one field per key of
  /// OMNICTRL_CONTROLLER_PARAMETERS (the C interface's [controller] keys).
  OMNICTRL_CONTROLLER_PARAMETERS(OMNICTRL_FIELD)

  std::uint32_t fault_wheel = 0;      ///< a wheel known to have lost torque, 1-based; 0 for none
  double fault_effectiveness = 1.0;   ///< the fraction of its torque it delivers, 0..1
  double fault_start = 0.0;           ///< controller time from which it does, s

  /// Nominal control period, s (> 0): the period handed to the controller
  /// when use_measured_period is false.
  double dt = 1e-3;
  /// Hand update's measured period to the controller (default), or dt.
  bool use_measured_period = true;

  /// The paper's parameters (the core's defaults, through the C interface):
  /// the kiwi, +-300 N m on every wheel, the clip allocation, dt = 1 ms; no
  /// joint names.
  static Parameters paper();
  /// The paper's parameters on a preset (n_wheels set to its count). For
  /// Robot::kCustom, the kiwi's wheels given one by one.
  static Parameters preset(Robot robot);

  /// The C parameters (the wrapper's own fields left out).
  omnictrl_params to_c() const noexcept;
  /// The C parameters into the wrapper's (joints, prefix, dt untouched).
  void assign(const omnictrl_params& c) noexcept;
};

#undef OMNICTRL_FIELD
#undef OMNICTRL_TYPE_choice
#undef OMNICTRL_TYPE_range
#undef OMNICTRL_TYPE_wheels
#undef OMNICTRL_TYPE_axes
#undef OMNICTRL_TYPE_flag
#undef OMNICTRL_TYPE_count
#undef OMNICTRL_TYPE_number

/// The outcome of configure or activate: ok, or the field at fault and the
/// whole message (which starts with the field).
struct Result {
  bool ok = true;
  std::string field;
  std::string message;

  explicit operator bool() const noexcept { return ok; }
  static Result success() { return Result{}; }
  static Result failure(std::string field, std::string message) {
    return Result{false, std::move(field), std::move(message)};
  }
};

/// Names to enums for ROS string parameters, the scenario file's
/// (omnictrl::names in parameter_names.hpp): "kiwi", "omni4", "mecanum4",
/// "custom"; "clip", "optimal"; "nonsingular", "paper"; "eq7", "eq21",
/// "off" ("limited" is the scenario's too, refused by configure: the C
/// interface does not implement it). A failure names `robot.preset`,
/// `controller.allocation`, `controller.cross_term` or `controller.compensation`.
Result parse_robot(std::string_view name, Robot& out);
Result parse_allocation(std::string_view name, Allocation& out);
Result parse_cross_term(std::string_view name, CrossTerm& out);
Result parse_compensation(std::string_view name, Compensation& out);

/// What update reads: the robot's world pose (x, y, theta; theta continuous,
/// not wrapped, like the reference's) and its body-frame velocity (vx, vy,
/// omega), from odometry (wheel encoders and a gyro, or an external pose).
struct State {
  Vec3 pose{};
  Vec3 velocity{};
};

/// The reference at the control time: q_r and q_r' (world frame).
struct Reference {
  Vec3 q{};
  Vec3 q_dot{};
};

/// A stamped reference sample (as a reference message carries it): q_r,
/// q_r', q_r'' at `stamp`.
struct ReferenceSample {
  double stamp = 0.0;
  Vec3 q{};
  Vec3 q_dot{};
  Vec3 q_ddot{};
};

/// The reference at `time` from a sample: its second-order Taylor
/// extrapolation (exact for a constant q_r''), so that a reference published
/// slower than the control loop still moves every period.
inline Reference hold(const ReferenceSample& s, double time) noexcept {
  const double h = time - s.stamp;
  Reference r;
  for (std::size_t i = 0; i < 3; ++i) {
    r.q[i] = s.q[i] + h * s.q_dot[i] + 0.5 * h * h * s.q_ddot[i];
    r.q_dot[i] = s.q_dot[i] + h * s.q_ddot[i];
  }
  return r;
}

/// As hold, for a reference source that may stop: a sample more than
/// `timeout` s old is frozen, q_r where the hold had it at stamp + timeout
/// and q_r' zero, so that the robot comes to rest there (`*stale`, when
/// given, says so). The freeze steps the velocity error by up to |q_r'|:
/// a safe stop needs the reference's speed well inside b2.
inline Reference hold(const ReferenceSample& s, double time, double timeout, bool* stale = nullptr) noexcept {
  const bool old = !(time - s.stamp <= timeout);
  if (stale) *stale = old;
  if (!old) return hold(s, time);
  Reference r = hold(s, s.stamp + timeout);
  r.q_dot = {0.0, 0.0, 0.0};
  return r;
}

/// A continuous yaw from wrapped measurements (odometry gives an angle in
/// (-pi, pi]; the controller needs theta continuous, as its reference is).
class YawUnwrapper {
 public:
  /// Starts at `continuous` (e.g. the reference's theta's branch of the
  /// first measurement; see reset_near).
  void reset(double continuous) noexcept {
    last_ = continuous;
    started_ = std::isfinite(continuous);
  }
  /// Starts on the branch of `wrapped` nearest to `near`.
  void reset_near(double wrapped, double near) noexcept { reset(near + wrap(wrapped - near)); }
  /// The continuous yaw of a wrapped measurement: the last one plus the
  /// wrapped difference. A non-finite measurement passes through (the
  /// controller then reports input_ok = false) and leaves the branch alone.
  double operator()(double wrapped) noexcept {
    if (!std::isfinite(wrapped)) return wrapped;
    if (!started_) {
      reset(wrapped);
      return wrapped;
    }
    last_ += wrap(wrapped - last_);
    return last_;
  }
  /// `a` wrapped into [-pi, pi).
  static double wrap(double a) noexcept {
    constexpr double kPi = 3.14159265358979323846;
    return a - 2.0 * kPi * std::floor((a + kPi) / (2.0 * kPi));
  }

 private:
  double last_ = 0.0;
  bool started_ = false;
};

/// One period's report (the C output's flags and terms).
struct Report {
  bool active = false;         ///< the controller ran (configured and active)
  bool constraint_ok = false;  ///< |e1| < b1 and |e2| < b2
  bool clipped = false;        ///< a barrier term was evaluated at a clipped error
  bool input_ok = false;       ///< measurements, reference, time and period finite, period > 0
  bool finite_ok = false;      ///< the torque law produced finite values
  std::uint32_t saturated = 0;  ///< bit i: wheel i + 1 at a torque limit
  Vec3 unmet{};                 ///< body-frame demand the wheels did not deliver, u - B tau
  Vec3 e1{};                    ///< pose error (11)
  Vec3 e2{};                    ///< velocity error (12)
  Vec3 margin1{};               ///< b1 - |e1|
  Vec3 margin2{};               ///< b2 - |e2|
  WheelArray effort_cmd{};      ///< the law's torques before the limits, N m
  double time = 0.0;            ///< controller time (since activate), s
  double period = 0.0;          ///< the period handed to the controller, s
  std::uint32_t flags = 0;      ///< the C interface's OMNICTRL_* bits

  bool any_saturated() const noexcept { return saturated != 0; }
  bool wheel_saturated(std::size_t i) const noexcept { return i < kMaxWheels && ((saturated >> i) & 1u) != 0; }
};

/// One period's output: the wheel efforts (torques within the limits, N m)
/// to write to the `<joint>/effort` command interfaces, and the report.
struct Command {
  WheelArray effort{};
  std::size_t n_wheels = 0;
  Report report{};
};

/// The lifecycle, as a ros2_control controller's.
enum class Lifecycle { kUnconfigured, kInactive, kActive };

/// The six state interfaces update reads, in State order: pose x, y, theta
/// (world frame), velocity vx, vy, omega (body frame).
inline constexpr std::array<std::string_view, 6> kOdometryInterfaces = {"x", "y", "theta", "vx", "vy", "omega"};

class TrackingController {
 public:
  TrackingController() = default;
  // The C storage is opaque: the object is neither copied nor moved.
  TrackingController(const TrackingController&) = delete;
  TrackingController& operator=(const TrackingController&) = delete;

  /// Validates `p` and builds the controller (unconfigured or inactive to
  /// inactive; refused while active). On failure the controller is left
  /// unconfigured and the result names the field.
  Result configure(const Parameters& p);

  /// Initialises the state at the measured pose and velocity and the
  /// reference, and sets the controller's time origin to `time` (inactive
  /// to active). Refused, naming `initial.q[i]`, when the pose error already
  /// lies outside the barrier bound b1 (the law is undefined there: start
  /// the reference at the robot); `initial.q`, `initial.V`, `reference` when
  /// not finite. The velocity error's bound is checked by the first update
  /// (report.constraint_ok).
  Result activate(const Vec3& pose, const Vec3& velocity, const Reference& ref, double time = 0.0);

  /// Active to inactive: update returns zero efforts from now on.
  void deactivate() noexcept {
    if (lifecycle_ == Lifecycle::kActive) lifecycle_ = Lifecycle::kInactive;
  }

  /// Back to unconfigured (from inactive or active).
  void cleanup() noexcept {
    lifecycle_ = Lifecycle::kUnconfigured;
    n_wheels_ = 0;
  }

  /// One control period at `time` (the clock activate was given), `period`
  /// s since the last. Calls omnictrl_step; no heap, no exception. Inactive:
  /// zero efforts, report.active false. A non-finite measurement, reference
  /// or time, or a period <= 0: zero efforts (clamped into the limits),
  /// report.input_ok false, the state untouched.
  Command update(double time, double period, const State& measured, const Reference& ref) noexcept {
    Command cmd;
    cmd.n_wheels = n_wheels_;
    if (lifecycle_ != Lifecycle::kActive) return cmd;
    Report& r = cmd.report;
    r.active = true;
    r.time = time - t0_;
    r.period = use_measured_period_ ? period : dt_;
    if (!std::isfinite(r.time)) {
      // The C interface does not check its time (it only times a known
      // fault); the wrapper refuses it like any other bad input.
      for (std::size_t i = 0; i < n_wheels_; ++i) cmd.effort[i] = clamp(0.0, i);
      r.finite_ok = true;
      return cmd;
    }
    omnictrl_output out;
    const std::uint32_t f = omnictrl_step(&ctrl_, &state_, r.time, measured.pose.data(), measured.velocity.data(),
                                          ref.q.data(), ref.q_dot.data(), r.period, &out);
    r.flags = f;
    r.constraint_ok = (f & OMNICTRL_CONSTRAINT_OK) != 0;
    r.clipped = (f & OMNICTRL_CLIPPED) != 0;
    r.input_ok = (f & OMNICTRL_INPUT_OK) != 0;
    r.finite_ok = (f & OMNICTRL_FINITE_OK) != 0;
    r.saturated = (f & static_cast<std::uint32_t>(OMNICTRL_SATURATED_ALL)) / OMNICTRL_SATURATED_1;
    for (std::size_t i = 0; i < 3; ++i) {
      r.unmet[i] = out.unmet[i];
      r.e1[i] = out.e1[i];
      r.e2[i] = out.e2[i];
      r.margin1[i] = out.margin1[i];
      r.margin2[i] = out.margin2[i];
    }
    for (std::size_t i = 0; i < n_wheels_; ++i) {
      // The C interface promises finite torques within the limits; the
      // wrapper holds to it even if that promise broke.
      double u = out.tau[i];
      if (!std::isfinite(u)) {
        u = clamp(0.0, i);
        r.finite_ok = false;
      }
      cmd.effort[i] = u;
      r.effort_cmd[i] = out.tau_cmd[i];
    }
    return cmd;
  }

  Lifecycle lifecycle() const noexcept { return lifecycle_; }
  bool is_active() const noexcept { return lifecycle_ == Lifecycle::kActive; }
  std::size_t n_wheels() const noexcept { return n_wheels_; }
  /// The parameters of the last successful configure.
  const Parameters& parameters() const noexcept { return params_; }

  /// The command interfaces claimed: `<joint>/effort` per wheel, in wheel
  /// order (empty when unconfigured).
  std::vector<std::string> command_interface_names() const;
  /// The state interfaces read: `<odometry_prefix>/<x|y|theta|vx|vy|omega>`
  /// (kOdometryInterfaces order; empty when unconfigured). The C interface
  /// takes a pose and a body velocity, not wheel positions or speeds, so an
  /// odometry source provides them.
  std::vector<std::string> state_interface_names() const;

 private:
  double clamp(double u, std::size_t i) const noexcept {
    return u < tau_min_[i] ? tau_min_[i] : (u > tau_max_[i] ? tau_max_[i] : u);
  }

  omnictrl_controller ctrl_{};
  omnictrl_state state_{};
  Lifecycle lifecycle_ = Lifecycle::kUnconfigured;
  std::size_t n_wheels_ = 0;
  WheelArray tau_min_{};
  WheelArray tau_max_{};
  double dt_ = 0.0;
  bool use_measured_period_ = true;
  double t0_ = 0.0;
  Parameters params_{};
};

}  // namespace omnictrl

#endif  // OMNICTRL_CONTROLLER_HPP
