// omnictrl::load_parameters: Parameters from named parameters.

#include "omnictrl/parameter_source.hpp"

#include "omnictrl/parameter_names.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>
#include <utility>

namespace omnictrl {

namespace {

constexpr const char* kWheelLists[] = {names::robot_position_x, names::robot_position_y,
                                       names::robot_drive_angle_deg, names::robot_radius,
                                       names::robot_roller_angle_deg};
constexpr const char* kWheelFault[] = {names::faults_wheel, names::faults_wheel_effectiveness,
                                       names::faults_wheel_start};
constexpr double kRadiansPerDegree = 3.14159265358979323846 / 180.0;
constexpr const char* kGroups[] = {"robot.", "model.", "controller.", "faults."};

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// Reads names from a source, keeping the first failure.
class Loader {
 public:
  explicit Loader(const ParameterSource& source) : source_(source) {}

  const Result& result() const { return result_; }
  bool ok() const { return result_.ok; }

  void fail(const std::string& name, const std::string& what) {
    if (result_.ok) result_ = Result::failure(name, name + what);
  }
  void fail(Result r) {
    if (result_.ok) result_ = std::move(r);
  }

  // True when `name` is set (and of the right type): then `out` holds it.
  template <typename T>
  bool read(const std::string& name, T& out, const char* expected) {
    if (!ok()) return false;
    T value{};
    switch (source_.get(name, value)) {
      case Lookup::kUnset:
        return false;
      case Lookup::kWrongType:
        fail(name, std::string(": wrong type: expected ") + expected);
        return false;
      case Lookup::kFound:
        break;
    }
    out = std::move(value);
    return true;
  }

  void number(const std::string& name, double& out) { read(name, out, "a number"); }

  void flag(const std::string& name, bool& out) { read(name, out, "a bool"); }

  void count(const std::string& name, std::uint32_t& out) {
    std::int64_t v = 0;
    if (!read(name, v, "an integer")) return;
    if (v < 0 || v > static_cast<std::int64_t>(std::numeric_limits<std::uint32_t>::max())) {
      return fail(name, " = " + std::to_string(v) + ": allowed range: >= 0");
    }
    out = static_cast<std::uint32_t>(v);
  }

  void axes(const std::string& name, Vec3& out) {
    std::vector<double> v;
    if (!read(name, v, "a list of numbers")) return;
    if (v.size() != 3) return fail(name, ": " + std::to_string(v.size()) + " values given for 3 axes (x, y, theta)");
    std::copy(v.begin(), v.end(), out.begin());
  }

  void range(const std::string& name, std::array<double, 2>& out) {
    std::vector<double> v;
    if (!read(name, v, "a list of numbers")) return;
    if (v.size() != 2) return fail(name, ": " + std::to_string(v.size()) + " values given for [lo, hi]");
    std::copy(v.begin(), v.end(), out.begin());
  }

  // n values, or (when `one_for_all`) one for every wheel; past n, the last one.
  void wheels(const std::string& name, WheelArray& out, std::size_t n, bool one_for_all) {
    std::vector<double> v;
    if (!read(name, v, "a list of numbers")) return;
    if (v.size() != n && !(one_for_all && v.size() == 1)) {
      return fail(name, ": " + std::to_string(v.size()) + " values given for robot.n_wheels = " + std::to_string(n) +
                            (one_for_all ? " (or one for every wheel)" : ""));
    }
    for (std::size_t i = 0; i < kMaxWheels; ++i) out[i] = v[std::min(i, v.size() - 1)];
  }

  template <typename E>
  void choice(const std::string& name, E& out, Result (*parse)(std::string_view, E&)) {
    std::string s;
    if (!read(name, s, "a string")) return;
    Result r = parse(s, out);
    if (!r) fail(std::move(r));
  }

  bool is_set(const std::string& name) const {
    const std::vector<std::string> names = source_.names();
    return std::find(names.begin(), names.end(), name) != names.end();
  }

 private:
  const ParameterSource& source_;
  Result result_;
};

}  // namespace

std::vector<std::string> parameter_names() {
  std::vector<std::string> n = {"joints", "odometry_prefix", "dt", "use_measured_period", names::robot_preset,
                                "robot.n_wheels"};
  for (const char* w : kWheelLists) n.emplace_back(w);
#define OMNICTRL_NAME(section, key, reader) n.emplace_back(section #key);
#define OMNICTRL_MODEL(key, reader) OMNICTRL_NAME("model.", key, reader)
#define OMNICTRL_CONTROLLER(key, reader) OMNICTRL_NAME("controller.", key, reader)
  OMNICTRL_MODEL_PARAMETERS(OMNICTRL_MODEL)
  OMNICTRL_CONTROLLER_PARAMETERS(OMNICTRL_CONTROLLER)
#undef OMNICTRL_CONTROLLER
#undef OMNICTRL_MODEL
#undef OMNICTRL_NAME
  for (const char* f : kWheelFault) n.emplace_back(f);
  return n;
}

Result load_parameters(const ParameterSource& source, Parameters& out) {
  Parameters p = Parameters::paper();
  Loader l(source);

  const std::vector<std::string> known = parameter_names();
  for (const std::string& name : source.names()) {
    const bool ours = std::any_of(std::begin(kGroups), std::end(kGroups), [&](const char* g) { return starts_with(name, g); });
    if (ours && std::find(known.begin(), known.end(), name) == known.end()) {
      l.fail(name, ": unknown parameter");
    }
  }

  l.read("joints", p.joints, "a list of strings");
  l.read("odometry_prefix", p.odometry_prefix, "a string");
  l.number("dt", p.dt);
  l.flag("use_measured_period", p.use_measured_period);

  // The robot, then how many wheels it has (which sizes the per-wheel lists).
  l.choice(names::robot_preset, p.robot, parse_robot);
  const bool custom = p.robot == Robot::kCustom;
  std::vector<double> xs;
  if (custom) l.read(names::robot_position_x, xs, "a list of numbers");
  p.n_wheels = (p.robot == Robot::kOmni4 || p.robot == Robot::kMecanum4) ? 4
               : custom && !xs.empty()                                   ? static_cast<std::uint32_t>(xs.size())
                                                                         : 3;
  l.count("robot.n_wheels", p.n_wheels);
  if (l.ok() && p.n_wheels > kMaxWheels) {
    l.fail("robot.n_wheels", " = " + std::to_string(p.n_wheels) + ": allowed range: from 3 to 8 wheels");
  }
  const std::size_t n = p.n_wheels;
  if (custom) {
    for (const char* name : kWheelLists) {
      const bool optional = std::string_view(name) == names::robot_roller_angle_deg;
      if (!optional && l.ok() && !l.is_set(name)) l.fail(name, ": required for robot.preset = custom");
    }
    WheelArray px{}, py{}, angle{}, rad{}, roller{};
    l.wheels(names::robot_position_x, px, n, false);
    l.wheels(names::robot_position_y, py, n, false);
    l.wheels(names::robot_drive_angle_deg, angle, n, false);
    l.wheels(names::robot_radius, rad, n, false);
    l.wheels(names::robot_roller_angle_deg, roller, n, false);
    for (std::size_t i = 0; i < kMaxWheels; ++i) {
      const double a = angle[i] * kRadiansPerDegree;  // the drive direction, from the body x axis
      p.wheels[i] = i < n ? Wheel{{px[i], py[i]}, {std::cos(a), std::sin(a)}, rad[i], roller[i]} : Wheel{};
    }
  } else {
    for (const char* name : kWheelLists) {
      if (l.ok() && l.is_set(name)) l.fail(name, ": read only for robot.preset = custom");
    }
  }

  // [model] and [controller] under the scenario file's names (parameter_names.hpp).
#define OMNICTRL_READ_number(section, out, key) l.number(section #key, out.key);
#define OMNICTRL_READ_count(section, out, key) l.count(section #key, out.key);
#define OMNICTRL_READ_flag(section, out, key) l.flag(section #key, out.key);
#define OMNICTRL_READ_axes(section, out, key) l.axes(section #key, out.key);
#define OMNICTRL_READ_range(section, out, key) l.range(section #key, out.key);
#define OMNICTRL_READ_wheels(section, out, key) l.wheels(section #key, out.key, n, true);
#define OMNICTRL_READ_choice(section, out, key) l.choice(section #key, out.key, parse_##key);
#define OMNICTRL_MODEL(key, reader) OMNICTRL_READ_##reader("model.", p.model, key)
#define OMNICTRL_CONTROLLER(key, reader) OMNICTRL_READ_##reader("controller.", p, key)
  OMNICTRL_MODEL_PARAMETERS(OMNICTRL_MODEL)
  OMNICTRL_CONTROLLER_PARAMETERS(OMNICTRL_CONTROLLER)
#undef OMNICTRL_CONTROLLER
#undef OMNICTRL_MODEL
#undef OMNICTRL_READ_choice
#undef OMNICTRL_READ_wheels
#undef OMNICTRL_READ_range
#undef OMNICTRL_READ_axes
#undef OMNICTRL_READ_flag
#undef OMNICTRL_READ_count
#undef OMNICTRL_READ_number

  l.count(names::faults_wheel, p.fault_wheel);
  l.number(names::faults_wheel_effectiveness, p.fault_effectiveness);
  l.number(names::faults_wheel_start, p.fault_start);

  if (!l.ok()) return l.result();
  out = std::move(p);
  return Result::success();
}

}  // namespace omnictrl
