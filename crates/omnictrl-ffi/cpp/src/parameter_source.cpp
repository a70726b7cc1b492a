// omnictrl::load_parameters: Parameters from named parameters.

#include "omnictrl/parameter_source.hpp"

#include <algorithm>
#include <limits>
#include <utility>

namespace omnictrl {

namespace {

constexpr const char* kWheelLists[] = {
    "robot.wheels.position_x",  "robot.wheels.position_y", "robot.wheels.direction_x",
    "robot.wheels.direction_y", "robot.wheels.radius",     "robot.wheels.roller_angle_deg",
};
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
  std::vector<std::string> n = {"joints", "odometry_prefix", "dt", "use_measured_period", "robot.preset",
                                "robot.n_wheels"};
  for (const char* w : kWheelLists) n.emplace_back(w);
  for (const char* m : {"m", "L", "r", "Iv", "Iw", "c", "n"}) n.push_back(std::string("model.") + m);
  for (const char* c : {"k1", "k2", "b1", "b2", "L1", "L2", "r1", "r2", "rho", "rho_w", "rbf_nodes", "rbf_centre_lo",
                        "rbf_centre_hi", "rbf_width", "tau_min", "tau_max", "cross_term", "cross_eps", "compensation",
                        "barrier_clip", "allocation", "allocation_regularisation", "allocation_max_iterations"}) {
    n.push_back(std::string("controller.") + c);
  }
  for (const char* f : {"wheel", "effectiveness", "start"}) n.push_back(std::string("faults.wheel.") + f);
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
  l.choice("robot.preset", p.robot, parse_robot);
  const bool custom = p.robot == Robot::kCustom;
  std::vector<double> radius;
  if (custom) l.read("robot.wheels.radius", radius, "a list of numbers");
  p.n_wheels = (p.robot == Robot::kOmni4 || p.robot == Robot::kMecanum4) ? 4
               : custom && !radius.empty()                               ? static_cast<std::uint32_t>(radius.size())
                                                                         : 3;
  l.count("robot.n_wheels", p.n_wheels);
  if (l.ok() && p.n_wheels > kMaxWheels) {
    l.fail("robot.n_wheels", " = " + std::to_string(p.n_wheels) + ": allowed range: from 3 to 8 wheels");
  }
  const std::size_t n = p.n_wheels;
  if (custom) {
    for (const char* name : kWheelLists) {
      const bool optional = std::string(name) == "robot.wheels.roller_angle_deg";
      if (!optional && l.ok() && !l.is_set(name)) l.fail(name, ": required for robot.preset = custom");
    }
    WheelArray px{}, py{}, dx{}, dy{}, rad{}, roller{};
    l.wheels("robot.wheels.position_x", px, n, false);
    l.wheels("robot.wheels.position_y", py, n, false);
    l.wheels("robot.wheels.direction_x", dx, n, false);
    l.wheels("robot.wheels.direction_y", dy, n, false);
    l.wheels("robot.wheels.radius", rad, n, false);
    l.wheels("robot.wheels.roller_angle_deg", roller, n, false);
    for (std::size_t i = 0; i < kMaxWheels; ++i) {
      p.wheels[i] = i < n ? Wheel{{px[i], py[i]}, {dx[i], dy[i]}, rad[i], roller[i]} : Wheel{};
    }
  } else {
    for (const char* name : kWheelLists) {
      if (l.ok() && l.is_set(name)) l.fail(name, ": read only for robot.preset = custom");
    }
  }

  l.number("model.m", p.model.m);
  l.number("model.L", p.model.L);
  l.number("model.r", p.model.r);
  l.number("model.Iv", p.model.Iv);
  l.number("model.Iw", p.model.Iw);
  l.number("model.c", p.model.c);
  l.number("model.n", p.model.n);

  l.axes("controller.k1", p.k1);
  l.axes("controller.k2", p.k2);
  l.axes("controller.b1", p.b1);
  l.axes("controller.b2", p.b2);
  l.axes("controller.L1", p.L1);
  l.axes("controller.L2", p.L2);
  l.number("controller.r1", p.r1);
  l.number("controller.r2", p.r2);
  l.number("controller.rho", p.rho);
  l.number("controller.rho_w", p.rho_w);
  l.count("controller.rbf_nodes", p.rbf_nodes);
  l.number("controller.rbf_centre_lo", p.rbf_centre_lo);
  l.number("controller.rbf_centre_hi", p.rbf_centre_hi);
  l.number("controller.rbf_width", p.rbf_width);
  l.wheels("controller.tau_min", p.tau_min, n, true);
  l.wheels("controller.tau_max", p.tau_max, n, true);
  l.choice("controller.cross_term", p.cross_term, parse_cross_term);
  l.number("controller.cross_eps", p.cross_eps);
  l.choice("controller.compensation", p.compensation, parse_compensation);
  l.number("controller.barrier_clip", p.barrier_clip);
  l.choice("controller.allocation", p.allocation, parse_allocation);
  l.number("controller.allocation_regularisation", p.allocation_regularisation);
  l.count("controller.allocation_max_iterations", p.allocation_max_iterations);

  l.count("faults.wheel.wheel", p.fault_wheel);
  l.number("faults.wheel.effectiveness", p.fault_effectiveness);
  l.number("faults.wheel.start", p.fault_start);

  if (!l.ok()) return l.result();
  out = std::move(p);
  return Result::success();
}

}  // namespace omnictrl
