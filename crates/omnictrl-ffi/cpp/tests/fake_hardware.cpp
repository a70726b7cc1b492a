// A fake hardware loop for omnictrl::TrackingController: the lifecycle a
// ros2_control controller manager drives (configure, activate, update at
// 1 kHz, deactivate), closed on a robot simulated here.
//
// The plant is the rigid-body model of any wheel layout (docs/robots.md),
// derived here from the same wheels the controller is given:
//   M V' = n J^T tau - c J^T J V + m w (vy, -vx, 0),  M = diag(m, m, Iv) + Iw J^T J,
//   q' = R(theta) V,
// integrated by explicit Euler at a tenth of the control period. Checked:
// - the paper's kiwi and the omni4 preset track the paper's sinusoidal
//   reference for 20 s (max |q - q_r| over the last 5 s under 0.1, under the
//   bounds b1 throughout, inside the constraint set every period), under
//   torque limits tight enough to saturate, every effort finite, within its
//   limits (at a limit when reported saturated) and zero past the wheel
//   count, the demand met while nothing saturates; omni4 through a reference
//   sampled at 50 Hz (second-order hold), a measured period with jitter and a
//   plant 10 % heavier than the controller's model; a custom mecanum
//   rectangle; and the kiwi whose reference messages stop at 10 s, brought
//   to rest where the reference hold froze it, inside the constraint set;
// - no heap allocation in update (malloc and operator new counted);
// - a NaN or infinite measurement, reference or time, or a bad period gives
//   finite efforts within the limits and report.input_ok false, and the loop
//   goes on tracking after a dropped sample;
// - configure refuses bad parameters naming the field; activate refuses a
//   start outside the barrier bound; lifecycle order is enforced;
// - update after deactivate gives zero effort;
// - parameters loaded by name as a ROS node would (the YAML examples of
//   docs/ros2.md, as maps: the loops above run them), and the loader's
//   errors naming the parameter;
// - the claimed interfaces, the reference hold and the yaw unwrapper.
// Exit status 0 on success.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <new>
#include <string>
#include <variant>

#include "omnictrl/controller.hpp"
#include "omnictrl/parameter_source.hpp"

// ---- Allocation counting --------------------------------------------------
// Linked with -Wl,--wrap=malloc,... so that the static library's calls land
// here too; operator new is replaced (it would otherwise allocate inside the
// shared C++ runtime, out of the wrappers' reach).

namespace {
std::atomic<long> g_allocations{0};
}

extern "C" {
void* __real_malloc(std::size_t);
void* __real_calloc(std::size_t, std::size_t);
void* __real_realloc(void*, std::size_t);
int __real_posix_memalign(void**, std::size_t, std::size_t);
void* __real_aligned_alloc(std::size_t, std::size_t);
void* __real_memalign(std::size_t, std::size_t);

void* __wrap_malloc(std::size_t n) {
  ++g_allocations;
  return __real_malloc(n);
}
void* __wrap_calloc(std::size_t k, std::size_t n) {
  ++g_allocations;
  return __real_calloc(k, n);
}
void* __wrap_realloc(void* p, std::size_t n) {
  ++g_allocations;
  return __real_realloc(p, n);
}
int __wrap_posix_memalign(void** p, std::size_t a, std::size_t n) {
  ++g_allocations;
  return __real_posix_memalign(p, a, n);
}
void* __wrap_aligned_alloc(std::size_t a, std::size_t n) {
  ++g_allocations;
  return __real_aligned_alloc(a, n);
}
void* __wrap_memalign(std::size_t a, std::size_t n) {
  ++g_allocations;
  return __real_memalign(a, n);
}
}

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = __real_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return ::operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  ++g_allocations;
  void* p = nullptr;
  if (__real_posix_memalign(&p, static_cast<std::size_t>(a), n ? n : 1) == 0) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return ::operator new(n, a); }
// operator delete is not replaced: the C++ runtime's frees with free(),
// which matches the malloc and posix_memalign above.

// ---- Checks ----------------------------------------------------------------

namespace {

using omnictrl::Command;
using omnictrl::kMaxWheels;
using omnictrl::Parameters;
using omnictrl::Reference;
using omnictrl::ReferenceSample;
using omnictrl::Robot;
using omnictrl::TrackingController;
using omnictrl::Vec3;
using omnictrl::WheelArray;

int g_failures = 0;

void fail(const char* where, const std::string& what) {
  std::fprintf(stderr, "FAILED: %s: %s\n", where, what.c_str());
  ++g_failures;
}

#define CHECK(cond, what)          \
  do {                             \
    if (!(cond)) {                 \
      fail(__func__, (what));      \
      return;                      \
    }                              \
  } while (0)

// The paper's reference and its first two derivatives.
ReferenceSample paper_reference(double t) {
  ReferenceSample s;
  s.stamp = t;
  s.q = {1.5 * std::sin(0.1 * t), std::sin(0.2 * t), std::sin(0.1 * t)};
  s.q_dot = {0.15 * std::cos(0.1 * t), 0.2 * std::cos(0.2 * t), 0.1 * std::cos(0.1 * t)};
  s.q_ddot = {-0.015 * std::sin(0.1 * t), -0.04 * std::sin(0.2 * t), -0.01 * std::sin(0.1 * t)};
  return s;
}

// The paper's robot's mass, inertias, friction and gear.
constexpr double kMass = 9, kIv = 11, kIw = 0.05, kFriction = 0.02, kGear = 1;

// The rigid-body model of the wheels in `w`, n of them.
class Plant {
 public:
  Plant(const std::array<omnictrl::Wheel, kMaxWheels>& w, std::size_t n, double mass) : n_(n), m_(mass) {
    for (std::size_t i = 0; i < n; ++i) {
      const double norm = std::hypot(w[i].direction[0], w[i].direction[1]);
      const double dx = w[i].direction[0] / norm, dy = w[i].direction[1] / norm;
      const double tg = std::tan(w[i].roller_angle_deg * std::acos(-1.0) / 180);
      const double ex = dx - tg * dy, ey = dy + tg * dx, px = w[i].position[0], py = w[i].position[1];
      J_[i] = {ex / w[i].radius, ey / w[i].radius, (px * ey - py * ex) / w[i].radius};
    }
    for (std::size_t a = 0; a < 3; ++a)
      for (std::size_t b = 0; b < 3; ++b)
        for (std::size_t i = 0; i < n; ++i) G_[a][b] += J_[i][a] * J_[i][b];
    double M[3][3];
    for (std::size_t a = 0; a < 3; ++a)
      for (std::size_t b = 0; b < 3; ++b) M[a][b] = kIw * G_[a][b] + (a != b ? 0 : a < 2 ? m_ : kIv);
    const double d = M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
                     M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                     M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
    for (std::size_t i = 0; i < 3; ++i)
      for (std::size_t j = 0; j < 3; ++j) {
        const std::size_t r0 = (j + 1) % 3, r1 = (j + 2) % 3, c0 = (i + 1) % 3, c1 = (i + 2) % 3;
        Minv_[i][j] = (M[r0][c0] * M[r1][c1] - M[r0][c1] * M[r1][c0]) / d;
      }
  }

  // Holds `tau` for `period`, in ten Euler steps.
  void advance(const WheelArray& tau, double period) {
    const double h = period / 10;
    for (int s = 0; s < 10; ++s) {
      Vec3 force = {m_ * v[2] * v[1], -m_ * v[2] * v[0], 0};
      for (std::size_t a = 0; a < 3; ++a) {
        for (std::size_t i = 0; i < n_; ++i) force[a] += kGear * J_[i][a] * tau[i];
        for (std::size_t b = 0; b < 3; ++b) force[a] -= kFriction * G_[a][b] * v[b];
      }
      const double th = q[2];
      q[0] += h * (std::cos(th) * v[0] - std::sin(th) * v[1]);
      q[1] += h * (std::sin(th) * v[0] + std::cos(th) * v[1]);
      q[2] += h * v[2];
      for (std::size_t a = 0; a < 3; ++a)
        v[a] += h * (Minv_[a][0] * force[0] + Minv_[a][1] * force[1] + Minv_[a][2] * force[2]);
    }
  }

  Vec3 q{0.4, -0.4, 0.3};  // the paper's initial pose and body velocity
  Vec3 v{0.1, 0.1, 0.1};

 private:
  std::size_t n_;
  double m_;
  std::array<Vec3, kMaxWheels> J_{};
  double G_[3][3] = {};
  double Minv_[3][3] = {};
};

std::array<omnictrl::Wheel, kMaxWheels> omni4_wheels(double L, double r) {
  std::array<omnictrl::Wheel, kMaxWheels> w{};
  for (std::size_t i = 0; i < 4; ++i) {
    const double a = (45.0 + 90.0 * static_cast<double>(i)) * std::acos(-1.0) / 180;
    w[i] = {{L * std::cos(a), L * std::sin(a)}, {-std::sin(a), std::cos(a)}, r, 0};
  }
  return w;
}

std::vector<std::string> joint_names(std::size_t n) {
  std::vector<std::string> j;
  for (std::size_t i = 0; i < n; ++i) j.push_back("wheel_" + std::to_string(i + 1) + "_joint");
  return j;
}

// Named parameters as a ROS node holds them (YAML gives integers, doubles,
// bools, strings and lists of them).
class MapSource : public omnictrl::ParameterSource {
 public:
  using Value = std::variant<double, std::int64_t, bool, std::string, std::vector<double>, std::vector<std::int64_t>,
                             std::vector<std::string>>;
  MapSource(std::initializer_list<std::pair<const std::string, Value>> v) : values(v) {}

  std::vector<std::string> names() const override {
    std::vector<std::string> n;
    for (const auto& kv : values) n.push_back(kv.first);
    return n;
  }
  omnictrl::Lookup get(const std::string& name, double& out) const override {
    const Value* v = find(name);
    if (!v) return omnictrl::Lookup::kUnset;
    if (const auto* d = std::get_if<double>(v)) return out = *d, omnictrl::Lookup::kFound;
    if (const auto* i = std::get_if<std::int64_t>(v)) return out = static_cast<double>(*i), omnictrl::Lookup::kFound;
    return omnictrl::Lookup::kWrongType;
  }
  omnictrl::Lookup get(const std::string& name, std::vector<double>& out) const override {
    const Value* v = find(name);
    if (!v) return omnictrl::Lookup::kUnset;
    if (const auto* d = std::get_if<std::vector<double>>(v)) return out = *d, omnictrl::Lookup::kFound;
    if (const auto* i = std::get_if<std::vector<std::int64_t>>(v)) {
      out.assign(i->begin(), i->end());
      return omnictrl::Lookup::kFound;
    }
    return omnictrl::Lookup::kWrongType;
  }
  omnictrl::Lookup get(const std::string& name, std::int64_t& out) const override { return get_as(name, out); }
  omnictrl::Lookup get(const std::string& name, bool& out) const override { return get_as(name, out); }
  omnictrl::Lookup get(const std::string& name, std::string& out) const override { return get_as(name, out); }
  omnictrl::Lookup get(const std::string& name, std::vector<std::string>& out) const override {
    return get_as(name, out);
  }

  std::map<std::string, Value> values;

 private:
  const Value* find(const std::string& name) const {
    const auto it = values.find(name);
    return it == values.end() ? nullptr : &it->second;
  }
  template <typename T>
  omnictrl::Lookup get_as(const std::string& name, T& out) const {
    const Value* v = find(name);
    if (!v) return omnictrl::Lookup::kUnset;
    if (const auto* t = std::get_if<T>(v)) return out = *t, omnictrl::Lookup::kFound;
    return omnictrl::Lookup::kWrongType;
  }
};

using Doubles = std::vector<double>;
using Strings = std::vector<std::string>;

// docs/ros2.md, "Parameters": the kiwi.
MapSource kiwi_yaml() {
  return {
      {"joints", Strings{"wheel_1_joint", "wheel_2_joint", "wheel_3_joint"}},
      {"odometry_prefix", std::string("odometry")},
      {"dt", 0.001},
      {"robot.preset", std::string("kiwi")},
      {"model.m", 9.0}, {"model.L", 0.4}, {"model.r", 0.05}, {"model.Iv", 11.0},
      {"model.Iw", 0.05}, {"model.c", 0.02}, {"model.n", 1.0},
      {"controller.k1", Doubles{0.5, 0.5, 0.5}},
      {"controller.k2", Doubles{0.1, 0.1, 0.1}},
      {"controller.b1", Doubles{0.5, 0.5, 0.5}},
      {"controller.b2", Doubles{0.5, 0.5, 0.5}},
      {"controller.L1", Doubles{20.0, 20.0, 20.0}},
      {"controller.L2", Doubles{20.0, 20.0, 20.0}},
      {"controller.tau_min", Doubles{-1.5}},
      {"controller.tau_max", Doubles{1.5}},
      {"controller.allocation", std::string("clip")},
  };
}

// docs/ros2.md, "Parameters": the omni4 (YAML reads `m: 9` as an integer).
MapSource omni4_yaml() {
  return {
      {"joints", Strings{"front_left_wheel_joint", "rear_left_wheel_joint", "rear_right_wheel_joint",
                         "front_right_wheel_joint"}},
      {"robot.preset", std::string("omni4")},
      {"model.m", std::int64_t{9}}, {"model.L", 0.4}, {"model.r", 0.05}, {"model.Iv", std::int64_t{11}},
      {"controller.tau_min", Doubles{-1.2, -1.3, -1.4, -1.5}},
      {"controller.tau_max", Doubles{1.5, 1.6, 1.7, 1.8}},
      {"controller.allocation", std::string("optimal")},
  };
}

// docs/ros2.md, "Parameters": a custom mecanum rectangle.
MapSource mecanum_yaml() {
  return {
      {"joints", Strings{"fl", "fr", "rl", "rr"}},
      {"robot.preset", std::string("custom")},
      {"robot.position_x", Doubles{0.25, 0.25, -0.25, -0.25}},
      {"robot.position_y", Doubles{0.18, -0.18, 0.18, -0.18}},
      {"robot.drive_angle_deg", std::vector<std::int64_t>{0, 0, 0, 0}},
      {"robot.radius", Doubles{0.04, 0.04, 0.04, 0.04}},
      {"robot.roller_angle_deg", Doubles{-45.0, 45.0, 45.0, -45.0}},
      {"controller.tau_min", Doubles{-2.0}},
      {"controller.tau_max", Doubles{2.0}},
  };
}

Parameters load(const MapSource& source) {
  Parameters p;
  const omnictrl::Result r = omnictrl::load_parameters(source, p);
  if (!r) fail("load_parameters", r.message);
  return p;
}

struct LoopOptions {
  const char* name = "";
  Parameters params;
  std::array<omnictrl::Wheel, kMaxWheels> plant_wheels{};
  double plant_mass = kMass;
  int reference_every = 1;     // control periods per reference sample
  double jitter = 0.0;         // relative amplitude of the period's jitter
  long drop_sample_at = -1;    // a period whose pose measurement is NaN
  double reference_stops_at = INFINITY;  // when the reference messages stop, s
};

// How old a reference sample may be before the hold freezes it, s.
constexpr double kReferenceTimeout = 0.1;

// Every per-period check of the efforts and the report; empty when fine.
const char* check_command(const Command& c, const Parameters& p) {
  const auto& r = c.report;
  if (!r.active || !r.input_ok || !r.finite_ok) return "inactive, inputs or law not finite";
  if (!r.constraint_ok) return "left the constraint set";
  if (c.n_wheels != p.n_wheels) return "wheel count";
  if (r.saturated >> p.n_wheels) return "saturation bit past the wheel count";
  for (std::size_t i = 0; i < kMaxWheels; ++i) {
    const double u = c.effort[i];
    if (!std::isfinite(u) || !std::isfinite(r.effort_cmd[i])) return "effort not finite";
    if (i >= p.n_wheels) {
      if (u != 0) return "effort past the wheel count";
      continue;
    }
    if (u < p.tau_min[i] || u > p.tau_max[i]) return "effort beyond its limits";
    if (r.wheel_saturated(i) && u != p.tau_min[i] && u != p.tau_max[i]) return "saturated wheel not at a limit";
  }
  for (std::size_t a = 0; a < 3; ++a) {
    if (!std::isfinite(r.unmet[a])) return "unmet demand not finite";
    if (!r.any_saturated() && std::fabs(r.unmet[a]) > 1e-9) return "demand unmet, nothing saturated";
  }
  return nullptr;
}

// 20 s at 1 kHz of the paper's reference, on a ROS-like clock that does not start at zero.
void closed_loop(const LoopOptions& o) {
  static TrackingController ctrl;  // about 11 KB: static storage rather than the stack
  const Parameters& p = o.params;
  const omnictrl::Result configured = ctrl.configure(p);
  CHECK(configured, std::string(o.name) + ": configure: " + configured.message);
  Plant plant(o.plant_wheels, p.n_wheels, o.plant_mass);

  const double dt = 1e-3, clock0 = 1.7e9;  // seconds since the epoch, as a ROS clock gives
  const long steps = 20000;
  ReferenceSample sample = paper_reference(0);
  const omnictrl::Result activated = ctrl.activate(plant.q, plant.v, omnictrl::hold(sample, 0), clock0);
  CHECK(activated, std::string(o.name) + ": activate: " + activated.message);

  double err_all = 0, err_last = 0, peak_effort = 0;
  long saturated = 0;
  double time = clock0, period = dt;
  const long allocations_before = g_allocations.load();
  for (long k = 0; k < steps; ++k) {
    const double t = time - clock0;
    // A reference message arrives (until they stop).
    if (k % o.reference_every == 0 && t < o.reference_stops_at) sample = paper_reference(t);
    bool stale = false;
    const Reference ref = omnictrl::hold(sample, t, kReferenceTimeout, &stale);
    // Fresh while messages flow; stale a timeout (and a message period) after they stop.
    const double stale_from = o.reference_stops_at + kReferenceTimeout + o.reference_every * dt;
    CHECK(stale ? t > o.reference_stops_at : t < stale_from, std::string(o.name) + ": stale at t = " + std::to_string(t));
    omnictrl::State measured{plant.q, plant.v};
    if (k == o.drop_sample_at) measured.pose[1] = std::nan("");
    const Command cmd = ctrl.update(time, period, measured, ref);
    if (k == o.drop_sample_at) {
      CHECK(!cmd.report.input_ok && cmd.report.active, std::string(o.name) + ": dropped sample not reported");
      for (std::size_t i = 0; i < kMaxWheels; ++i)
        CHECK(cmd.effort[i] == 0.0, std::string(o.name) + ": dropped sample: non-zero effort");
    } else if (const char* why = check_command(cmd, p)) {
      CHECK(false, std::string(o.name) + " at t = " + std::to_string(t) + ": " + why);
    }
    if (cmd.report.any_saturated()) ++saturated;
    for (std::size_t i = 0; i < p.n_wheels; ++i) peak_effort = std::fmax(peak_effort, std::fabs(cmd.effort[i]));
    // The hardware holds the efforts until the next update.
    const double next = dt * (1.0 + o.jitter * std::sin(0.7 * static_cast<double>(k)));
    plant.advance(cmd.effort, next);
    time += next;
    period = next;
    // The error from the paper's reference, or from where the hold froze it.
    const Vec3 target = std::isinf(o.reference_stops_at)
                            ? paper_reference(time - clock0).q
                            : omnictrl::hold(sample, time - clock0, kReferenceTimeout).q;
    for (std::size_t a = 0; a < 3; ++a) {
      const double e = std::fabs(plant.q[a] - target[a]);
      err_all = std::fmax(err_all, e / p.b1[a]);
      if (time - clock0 > 15) err_last = std::fmax(err_last, e);
    }
  }
  const long allocations = g_allocations.load() - allocations_before;
  CHECK(allocations == 0, std::string(o.name) + ": " + std::to_string(allocations) + " allocations in the loop");
  CHECK(err_all < 1, std::string(o.name) + ": |q - q_r| reached the bound b1 (ratio " + std::to_string(err_all) + ")");
  CHECK(err_last < 0.1, std::string(o.name) + ": max |q - q_r| over the last 5 s = " + std::to_string(err_last));
  CHECK(saturated > 0, std::string(o.name) + ": the limits never saturated");
  const double speed = std::fmax(std::fabs(plant.v[0]), std::fmax(std::fabs(plant.v[1]), std::fabs(plant.v[2])));
  CHECK(std::isinf(o.reference_stops_at) || speed < 0.01, std::string(o.name) + ": not at rest: " + std::to_string(speed));
  std::printf(
      "fake_hardware: %s: max |q - q_r| over the last 5 s = %.4f, largest |q - q_r| / b1 = %.3f, "
      "%ld periods with a saturated wheel, peak |effort| %.3f N m, 0 allocations in %ld updates\n",
      o.name, err_last, err_all, saturated, peak_effort, steps);

  // Deactivated, the controller commands nothing.
  ctrl.deactivate();
  const Command idle = ctrl.update(time, dt, omnictrl::State{plant.q, plant.v}, omnictrl::hold(sample, time - clock0));
  CHECK(!idle.report.active, std::string(o.name) + ": update after deactivate reports active");
  for (const double u : idle.effort) CHECK(u == 0.0, std::string(o.name) + ": effort after deactivate");
  ctrl.cleanup();
}

// Uneven limits, tight enough that the first tenths of a second saturate.
void tight_limits(Parameters& p) {
  for (std::size_t i = 0; i < kMaxWheels; ++i) {
    p.tau_min[i] = -1.2 - 0.1 * static_cast<double>(i);
    p.tau_max[i] = 1.5 + 0.1 * static_cast<double>(i);
  }
}

void kiwi_loop() {
  LoopOptions o;
  o.name = "kiwi";
  o.params = load(kiwi_yaml());
  o.plant_wheels = o.params.wheels;  // the C interface fills in the kiwi's wheels
  o.drop_sample_at = 10000;
  closed_loop(o);
}

void stopping_reference_loop() {
  LoopOptions o;
  o.name = "kiwi, reference messages stop at 10 s";
  o.params = load(kiwi_yaml());
  o.plant_wheels = o.params.wheels;
  o.reference_every = 20;
  o.reference_stops_at = 10.0;
  closed_loop(o);
}

void omni4_loop() {
  LoopOptions o;
  o.name = "omni4 (optimal; 50 Hz reference, jittered period, plant 10 % heavier)";
  o.params = load(omni4_yaml());
  o.plant_wheels = omni4_wheels(o.params.model.L, o.params.model.r);
  o.plant_mass = 1.1 * kMass;
  o.reference_every = 20;
  o.jitter = 0.2;
  closed_loop(o);
}

void mecanum_loop() {
  LoopOptions o;
  o.name = "custom mecanum rectangle (clip)";
  o.params = load(mecanum_yaml());
  o.plant_wheels = o.params.wheels;
  closed_loop(o);
}

// What the loader reads, and how it refuses.
void loading() {
  const Parameters k = load(kiwi_yaml());
  Parameters expected = Parameters::paper();
  CHECK(k.robot == Robot::kKiwi && k.n_wheels == 3 && k.joints.size() == 3 && k.dt == 1e-3, "kiwi: robot");
  CHECK(k.k1 == expected.k1 && k.L2 == expected.L2 && k.model.Iv == expected.model.Iv, "kiwi: gains");
  for (std::size_t i = 0; i < kMaxWheels; ++i) CHECK(k.tau_min[i] == -1.5 && k.tau_max[i] == 1.5, "kiwi: limits");
  const Parameters o = load(omni4_yaml());
  CHECK(o.robot == Robot::kOmni4 && o.n_wheels == 4 && o.model.m == 9.0 && o.model.Iv == 11.0, "omni4: robot, model");
  CHECK(o.tau_min[3] == -1.5 && o.tau_max[3] == 1.8 && o.tau_max[7] == 1.8, "omni4: limits");
  CHECK(o.allocation == omnictrl::Allocation::kOptimal, "omni4: allocation");
  const Parameters m = load(mecanum_yaml());
  CHECK(m.robot == Robot::kCustom && m.n_wheels == 4 && m.wheels[1].position[1] == -0.18 &&
            m.wheels[3].roller_angle_deg == -45.0 && m.wheels[2].direction[0] == 1.0 && m.wheels[4].radius == 0.0,
        "custom: wheels");
  for (const MapSource& s : {kiwi_yaml(), omni4_yaml(), mecanum_yaml()}) {
    for (const auto& kv : s.values) {
      const std::vector<std::string> known = omnictrl::parameter_names();
      CHECK(std::find(known.begin(), known.end(), kv.first) != known.end(), kv.first + " not in parameter_names");
    }
  }

  // The scenario file's names and values: the range as [lo, hi], the cross term's "nonsingular".
  MapSource named = kiwi_yaml();
  named.values["controller.rbf_centre_range"] = Doubles{-2.0, 1.5};
  named.values["controller.cross_term"] = std::string("paper");
  named.values["controller.cross_eps"] = 1e-5;
  const Parameters n = load(named);
  CHECK(n.rbf_centre_range[0] == -2.0 && n.rbf_centre_range[1] == 1.5, "rbf_centre_range");
  CHECK(n.cross_term == omnictrl::CrossTerm::kPaper && n.cross_eps == 1e-5, "cross_term paper");
  named.values["controller.cross_term"] = std::string("nonsingular");
  CHECK(load(named).cross_term == omnictrl::CrossTerm::kNonSingular, "cross_term nonsingular");
  const omnictrl_params c = n.to_c();
  CHECK(c.rbf_centre_range[0] == -2.0 && c.rbf_centre_range[1] == 1.5 && c.cross_term == 1, "to_c");
  Parameters back;
  back.assign(c);
  CHECK(back.rbf_centre_range == n.rbf_centre_range && back.cross_term == n.cross_term, "assign");

  struct Bad {
    const char* what;
    std::string name;
    MapSource::Value value;
    std::string field;
  };
  const Bad bad[] = {
      {"two gains", "controller.k1", Doubles{0.5, 0.5}, "controller.k1"},
      {"gain as a string", "controller.k2", std::string("0.1"), "controller.k2"},
      {"joints as a string", "joints", std::string("wheel_1_joint"), "joints"},
      {"a typo", "controller.kl", Doubles{0.5, 0.5, 0.5}, "controller.kl"},
      {"a typo in faults", "faults.wheel.efficiency", 0.5, "faults.wheel.efficiency"},
      {"unknown preset", "robot.preset", std::string("hexa6"), "robot.preset"},
      {"unknown allocation", "controller.allocation", std::string("best"), "controller.allocation"},
      {"two limits for three wheels", "controller.tau_min", Doubles{-1, -1}, "controller.tau_min"},
      {"wheel list on a preset", "robot.radius", Doubles{0.05, 0.05, 0.05}, "robot.radius"},
      {"the old name of a wheel list", "robot.wheels.radius", Doubles{0.05, 0.05, 0.05}, "robot.wheels.radius"},
      {"nine wheels", "robot.n_wheels", std::int64_t{9}, "robot.n_wheels"},
      {"negative node count", "controller.rbf_nodes", std::int64_t{-1}, "controller.rbf_nodes"},
      {"a double for a count", "faults.wheel", 1.0, "faults.wheel"},
      {"the old name of the known fault", "faults.wheel.wheel", std::int64_t{1}, "faults.wheel.wheel"},
      {"the old spelling of nonsingular", "controller.cross_term", std::string("non_singular"),
       "controller.cross_term"},
      {"the old name of the range", "controller.rbf_centre_lo", -1.0, "controller.rbf_centre_lo"},
      {"a range of one number", "controller.rbf_centre_range", Doubles{-1.0}, "controller.rbf_centre_range"},
  };
  for (const Bad& b : bad) {
    MapSource s = kiwi_yaml();
    s.values[b.name] = b.value;
    Parameters p;
    const omnictrl::Result r = omnictrl::load_parameters(s, p);
    CHECK(!r && r.field == b.field && r.message.compare(0, b.field.size(), b.field) == 0,
          std::string(b.what) + ": " + (r ? "accepted" : r.message));
  }
  MapSource s = mecanum_yaml();
  s.values.erase("robot.drive_angle_deg");
  Parameters p;
  omnictrl::Result r = omnictrl::load_parameters(s, p);
  CHECK(!r && r.field == "robot.drive_angle_deg", "custom without directions: " + (r ? "accepted" : r.message));
  s = mecanum_yaml();
  s.values["robot.radius"] = Doubles{0.04, 0.04, 0.04};
  r = omnictrl::load_parameters(s, p);
  CHECK(!r && r.field == "robot.radius", "custom, uneven lists: " + (r ? "accepted" : r.message));
  // Values in range are configure's to judge: loaded, then refused with the C interface's field.
  s = kiwi_yaml();
  s.values["controller.b1"] = Doubles{0.5, 0.0, 0.5};
  CHECK(omnictrl::load_parameters(s, p), "a zero bound is configure's to refuse");
  static TrackingController ctrl;
  r = ctrl.configure(p);
  CHECK(!r && r.field == "controller.b1[1]", "zero bound: " + (r ? "accepted" : r.message));
  std::printf("fake_hardware: parameters loaded by name (kiwi, omni4, custom), refused naming the parameter\n");
}

// Bad measurements, references, times and periods.
void bad_inputs() {
  static TrackingController ctrl;
  Parameters p = Parameters::paper();
  p.joints = joint_names(3);
  tight_limits(p);
  CHECK(ctrl.configure(p), "configure");
  const Vec3 q{0.4, -0.4, 0.3}, v{0.1, 0.1, 0.1};
  const Reference ref = omnictrl::hold(paper_reference(0), 0);
  CHECK(ctrl.activate(q, v, ref, 0.0), "activate");
  const omnictrl::State good{q, v};
  CHECK(ctrl.update(0.0, 1e-3, good, ref).report.input_ok, "good input refused");

  const double nan = std::nan(""), inf = INFINITY;
  struct Case {
    const char* what;
    double time, period;
    omnictrl::State state;
    Reference ref;
  };
  Case cases[] = {
      {"NaN pose", 1e-3, 1e-3, {{nan, -0.4, 0.3}, v}, ref},
      {"NaN yaw", 1e-3, 1e-3, {{0.4, -0.4, nan}, v}, ref},
      {"infinite velocity", 1e-3, 1e-3, {q, {0.1, -inf, 0.1}}, ref},
      {"all NaN", 1e-3, 1e-3, {{nan, nan, nan}, {nan, nan, nan}}, ref},
      {"NaN reference", 1e-3, 1e-3, good, Reference{{nan, 0, 0}, ref.q_dot}},
      {"NaN reference velocity", 1e-3, 1e-3, good, Reference{ref.q, {0, 0, nan}}},
      {"NaN time", nan, 1e-3, good, ref},
      {"zero period", 1e-3, 0.0, good, ref},
      {"negative period", 1e-3, -1e-3, good, ref},
      {"NaN period", 1e-3, nan, good, ref},
  };
  const long allocations_before = g_allocations.load();
  for (const Case& c : cases) {
    const Command cmd = ctrl.update(c.time, c.period, c.state, c.ref);
    CHECK(cmd.report.active && !cmd.report.input_ok, std::string(c.what) + ": not reported");
    for (std::size_t i = 0; i < kMaxWheels; ++i) {
      const double u = cmd.effort[i];
      CHECK(std::isfinite(u), std::string(c.what) + ": effort not finite");
      CHECK(u == 0.0, std::string(c.what) + ": effort not zero");
      CHECK(i >= p.n_wheels || (u >= p.tau_min[i] && u <= p.tau_max[i]), std::string(c.what) + ": beyond limits");
    }
  }
  CHECK(g_allocations.load() == allocations_before, "allocation in update on bad input");
  // The state was left alone: the next good period is fine.
  const Command after = ctrl.update(2e-3, 1e-3, good, ref);
  CHECK(after.report.input_ok && after.report.constraint_ok, "good input after bad ones");
  std::printf("fake_hardware: NaN, infinite and bad-period inputs give finite, zero efforts, input_ok false\n");
}

void expect_refused(const Parameters& p, const std::string& field, const char* what) {
  static TrackingController ctrl;
  const omnictrl::Result r = ctrl.configure(p);
  if (r) return fail("configure", std::string(what) + ": accepted");
  if (r.field != field) return fail("configure", std::string(what) + ": field \"" + r.field + "\" for \"" + field + "\" (" + r.message + ")");
  if (r.message.compare(0, field.size(), field) != 0) return fail("configure", std::string(what) + ": message " + r.message);
  if (ctrl.lifecycle() != omnictrl::Lifecycle::kUnconfigured) fail("configure", std::string(what) + ": not left unconfigured");
  if (!ctrl.command_interface_names().empty()) fail("configure", std::string(what) + ": interfaces claimed");
  const Command cmd = ctrl.update(0.0, 1e-3, omnictrl::State{}, Reference{});
  for (const double u : cmd.effort)
    if (u != 0.0) fail("configure", std::string(what) + ": unconfigured update gives effort");
}

void bad_parameters() {
  Parameters good = Parameters::paper();
  good.joints = joint_names(3);
  Parameters p = good;
  p.k1[0] = std::nan("");
  expect_refused(p, "controller.k1[0]", "NaN k1");
  p = good;
  p.b1[1] = 0;
  expect_refused(p, "controller.b1[1]", "zero bound");
  p = good;
  p.model.m = -1;
  expect_refused(p, "model.m", "negative mass");
  p = good;
  p.tau_min[2] = 500;  // above tau_max[2] = 300
  expect_refused(p, "controller.tau_min[2]", "tau_min above tau_max");
  p = good;
  p.rbf_nodes = 0;
  expect_refused(p, "controller.rbf_nodes", "no RBF node");
  p = good;
  p.allocation = static_cast<omnictrl::Allocation>(7);
  expect_refused(p, "controller.allocation", "unknown allocation");
  p = good;
  p.fault_wheel = 4;
  expect_refused(p, "faults.wheel", "fault on a wheel the robot lacks");
  p = good;
  p.fault_wheel = 1;
  p.fault_effectiveness = 1.5;
  expect_refused(p, "faults.wheel_effectiveness", "an effectiveness above 1");
  p = good;
  p.robot = Robot::kOmni4;  // n_wheels still 3
  expect_refused(p, "robot.n_wheels", "omni4 on three wheels");
  p = Parameters::preset(Robot::kCustom);
  p.joints = joint_names(3);
  p.wheels[1].radius = 0;
  expect_refused(p, "robot.radius[1]", "zero radius");
  p = good;
  p.dt = 0;
  expect_refused(p, "dt", "zero dt");
  p = good;
  p.dt = std::nan("");
  expect_refused(p, "dt", "NaN dt");
  p = good;
  p.joints.pop_back();
  expect_refused(p, "joints", "two joints for three wheels");
  p = good;
  p.joints[1] = "";
  expect_refused(p, "joints[1]", "empty joint name");
  p = good;
  p.joints[2] = p.joints[0];
  expect_refused(p, "joints[2]", "repeated joint name");
  p = good;
  p.odometry_prefix.clear();
  expect_refused(p, "odometry_prefix", "empty prefix");

  Robot robot = Robot::kKiwi;
  omnictrl::Result r = omnictrl::parse_robot("hexa6", robot);
  CHECK(!r && r.field == "robot.preset", "parse_robot accepted hexa6: " + r.message);
  CHECK(omnictrl::parse_robot("mecanum4", robot) && robot == Robot::kMecanum4, "parse_robot mecanum4");
  omnictrl::Allocation a = omnictrl::Allocation::kClip;
  r = omnictrl::parse_allocation("best", a);
  CHECK(!r && r.field == "controller.allocation", "parse_allocation");
  CHECK(omnictrl::parse_allocation("optimal", a) && a == omnictrl::Allocation::kOptimal, "parse_allocation optimal");
  omnictrl::Compensation c = omnictrl::Compensation::kEq7;
  CHECK(!omnictrl::parse_compensation("eq8", c) && omnictrl::parse_compensation("off", c) &&
            c == omnictrl::Compensation::kOff,
        "parse_compensation");
  omnictrl::CrossTerm x = omnictrl::CrossTerm::kNonSingular;
  CHECK(!omnictrl::parse_cross_term("literal", x) && omnictrl::parse_cross_term("paper", x) &&
            x == omnictrl::CrossTerm::kPaper,
        "parse_cross_term");
  std::printf("fake_hardware: configure refuses bad parameters naming the field (e.g. \"%s\")\n", r.message.c_str());
}

void lifecycle_and_interfaces() {
  static TrackingController ctrl;
  const Vec3 q{0.4, -0.4, 0.3}, v{0.1, 0.1, 0.1};
  const Reference ref = omnictrl::hold(paper_reference(0), 0);
  omnictrl::Result r = ctrl.activate(q, v, ref);
  CHECK(!r && r.field == "lifecycle", "activate before configure");

  Parameters p = Parameters::preset(Robot::kOmni4);
  p.joints = {"front_left", "rear_left", "rear_right", "front_right"};
  p.odometry_prefix = "base_odometry";
  CHECK(ctrl.configure(p), "configure");
  const std::vector<std::string> cmd = ctrl.command_interface_names();
  CHECK(cmd.size() == 4 && cmd[0] == "front_left/effort" && cmd[3] == "front_right/effort", "command interfaces");
  const std::vector<std::string> st = ctrl.state_interface_names();
  CHECK(st.size() == 6 && st[0] == "base_odometry/x" && st[2] == "base_odometry/theta" && st[5] == "base_odometry/omega",
        "state interfaces");

  // A start outside the barrier bound b1 = 0.5 is refused, naming the axis.
  r = ctrl.activate({0.0, 0.0, 0.7}, v, Reference{{0, 0, 0}, {0, 0, 0}});
  CHECK(!r && r.field == "initial.q[2]", "start outside b1: " + r.message);
  r = ctrl.activate({0.0, std::nan(""), 0.0}, v, Reference{});
  CHECK(!r && r.field == "initial.q[1]", "NaN start: " + r.message);
  CHECK(ctrl.lifecycle() == omnictrl::Lifecycle::kInactive, "refused activate changed the lifecycle");
  CHECK(ctrl.update(0, 1e-3, omnictrl::State{q, v}, ref).effort[0] == 0.0, "inactive update gives effort");

  CHECK(ctrl.activate(q, v, ref, 5.0), "activate");
  r = ctrl.configure(p);
  CHECK(!r && r.field == "lifecycle", "configure while active");
  r = ctrl.activate(q, v, ref);
  CHECK(!r && r.field == "lifecycle", "activate while active");
  const Command c = ctrl.update(5.0, 1e-3, omnictrl::State{q, v}, ref);
  CHECK(c.report.active && c.report.input_ok && c.report.time == 0.0, "controller time starts at activate");
  bool moved = false;
  for (std::size_t i = 0; i < 4; ++i) moved = moved || c.effort[i] != 0.0;
  CHECK(moved, "active update gives no effort");

  ctrl.deactivate();
  const Command idle = ctrl.update(5.001, 1e-3, omnictrl::State{q, v}, ref);
  CHECK(!idle.report.active && idle.n_wheels == 4, "update after deactivate");
  for (const double u : idle.effort) CHECK(u == 0.0, "effort after deactivate");
  CHECK(ctrl.activate(q, v, ref, 6.0), "reactivate");
  CHECK(ctrl.update(6.0, 1e-3, omnictrl::State{q, v}, ref).report.active, "update after reactivate");
  ctrl.deactivate();
  ctrl.cleanup();
  CHECK(ctrl.command_interface_names().empty(), "interfaces after cleanup");
  std::printf("fake_hardware: lifecycle order, interfaces (%s, ..., %s) and zero effort after deactivate\n",
              cmd[0].c_str(), st[5].c_str());
}

void hold_and_unwrap() {
  // The hold is exact for a quadratic reference.
  ReferenceSample s{2.0, {1, 2, 3}, {0.5, -0.5, 0.1}, {0.2, 0.4, -0.6}};
  const Reference r = omnictrl::hold(s, 2.5);
  const double h = 0.5;
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(std::fabs(r.q[i] - (s.q[i] + h * s.q_dot[i] + 0.5 * h * h * s.q_ddot[i])) < 1e-15, "hold q");
    CHECK(std::fabs(r.q_dot[i] - (s.q_dot[i] + h * s.q_ddot[i])) < 1e-15, "hold q_dot");
  }
  // A stale sample is frozen at stamp + timeout, at rest.
  bool stale = true;
  const Reference fresh = omnictrl::hold(s, 2.05, 0.1, &stale);
  CHECK(!stale && fresh.q == omnictrl::hold(s, 2.05).q && fresh.q_dot == omnictrl::hold(s, 2.05).q_dot, "fresh hold");
  const Reference frozen = omnictrl::hold(s, 9.0, 0.1, &stale);
  CHECK(stale && frozen.q == omnictrl::hold(s, 2.1).q && frozen.q_dot == Vec3{}, "stale hold");
  CHECK(omnictrl::hold(s, 1e9, INFINITY, &stale).q_dot[0] != 0.0 && !stale, "no timeout");
  // A yaw turning through +-pi several times comes out continuous.
  omnictrl::YawUnwrapper unwrap;
  const double pi = std::acos(-1.0);
  unwrap.reset_near(omnictrl::YawUnwrapper::wrap(4 * pi + 0.1), 4 * pi);
  double truth = 4 * pi + 0.1;
  for (int k = 0; k < 3000; ++k) {
    truth += k < 1500 ? 0.02 : -0.03;  // 30 rad up, then 45 rad down
    const double got = unwrap(omnictrl::YawUnwrapper::wrap(truth));
    CHECK(std::fabs(got - truth) < 1e-9, "yaw unwrap at step " + std::to_string(k));
  }
  CHECK(std::isnan(unwrap(std::nan(""))), "unwrap passes NaN through");
  CHECK(std::fabs(unwrap(omnictrl::YawUnwrapper::wrap(truth)) - truth) < 1e-9, "unwrap after NaN");
  std::printf("fake_hardware: reference hold (and its timeout) and yaw unwrapping\n");
}

// The counters see an allocation (so that zero in the loops means something).
void counter_counts() {
  const long before = g_allocations.load();
  std::string* s = new std::string(100, 'x');  // operator new, twice
  void* volatile m = std::malloc(64);          // malloc, wrapped
  std::free(m);
  const long counted = g_allocations.load() - before;
  delete s;
  CHECK(counted >= 3, "allocation counter: " + std::to_string(counted) + " of at least 3");
}

}  // namespace

int main() {
  static_assert(sizeof(omnictrl_controller) == OMNICTRL_CONTROLLER_BYTES, "controller storage");
  counter_counts();
  loading();
  kiwi_loop();
  stopping_reference_loop();
  omni4_loop();
  mecanum_loop();
  bad_inputs();
  bad_parameters();
  lifecycle_and_interfaces();
  hold_and_unwrap();
  if (g_failures != 0) {
    std::fprintf(stderr, "fake_hardware: %d failure(s)\n", g_failures);
    return 1;
  }
  std::printf("fake_hardware: all checks passed\n");
  return 0;
}
