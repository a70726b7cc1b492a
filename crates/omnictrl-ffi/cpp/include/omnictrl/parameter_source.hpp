// omnictrl: Parameters from named parameters (ROS 2 parameters, or a map in
// a test), under the scenario file's names.
//
// Names (all optional; unset ones keep Parameters::paper()'s value):
//
//   joints                          string[]  one per wheel, in wheel order
//   odometry_prefix                 string    prefix of the odometry state interfaces
//   dt                              double    nominal control period, s
//   use_measured_period             bool      hand update's period to the controller
//   robot.preset                    string    kiwi | omni4 | mecanum4 | custom
//   robot.n_wheels                  int       the preset's count by default; a custom
//                                             robot's: the length of robot.position_x
//   robot.position_x                double[]  custom robot only, n_wheels entries each:
//   robot.position_y                double[]    contact points, m (body frame)
//   robot.drive_angle_deg           double[]    drive directions from the body x axis, degrees
//   robot.radius                    double[]    m
//   robot.roller_angle_deg          double[]    degrees (default 0: omni wheels)
//   model.<key>, controller.<key>   the scenario file's [model] and [controller] keys
//                                   the C interface carries, listed with their types
//                                   in omnictrl/parameter_names.hpp (generated): a
//                                   double, an int, a bool, double[3] per axis (x, y,
//                                   theta), double[] per wheel (n_wheels entries, or one
//                                   for every wheel), double[2] [lo, hi], or a string
//                                   (controller.cross_term: nonsingular | paper, ...)
//   faults.wheel                    int       a wheel known to have lost torque, 1-based; 0 none
//   faults.wheel_effectiveness      double    0..1
//   faults.wheel_start              double    controller time, s
//
// Every name under robot., model., controller. and faults. is the scenario
// file's (docs/scenarios.md), generated into omnictrl/parameter_names.hpp.
//
// An integer where a double is expected is taken (YAML reads `9` as an
// integer). A name under robot., model., controller. or faults. that is
// not above is refused, so that a typo does not pass unnoticed.

#ifndef OMNICTRL_PARAMETER_SOURCE_HPP
#define OMNICTRL_PARAMETER_SOURCE_HPP

#include <cstdint>
#include <string>
#include <vector>

#include "omnictrl/controller.hpp"

namespace omnictrl {

/// What a lookup found.
enum class Lookup { kUnset, kFound, kWrongType };

/// Named parameters: a ROS node's (see docs/ros2.md) or a test's.
class ParameterSource {
 public:
  virtual ~ParameterSource() = default;
  /// Every name that is set.
  virtual std::vector<std::string> names() const = 0;
  /// A double (an integer converts), a list of doubles (a list of integers
  /// converts), an integer, a bool, a string, a list of strings.
  virtual Lookup get(const std::string& name, double& out) const = 0;
  virtual Lookup get(const std::string& name, std::vector<double>& out) const = 0;
  virtual Lookup get(const std::string& name, std::int64_t& out) const = 0;
  virtual Lookup get(const std::string& name, bool& out) const = 0;
  virtual Lookup get(const std::string& name, std::string& out) const = 0;
  virtual Lookup get(const std::string& name, std::vector<std::string>& out) const = 0;
};

/// Every name load_parameters reads.
std::vector<std::string> parameter_names();

/// Parameters::paper() overridden by what `source` sets. Fails, naming the
/// parameter, on a wrong type, a list of the wrong length, an unknown name
/// in the omnictrl groups, an unknown preset or mode name, or wheel lists
/// for a preset. Value ranges are configure's (the C interface's) to check.
Result load_parameters(const ParameterSource& source, Parameters& out);

}  // namespace omnictrl

#endif  // OMNICTRL_PARAMETER_SOURCE_HPP
