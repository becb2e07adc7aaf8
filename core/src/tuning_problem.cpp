#include "ehatune/core/tuning_problem.hpp"

#include <array>
#include <cmath>

#include "check.hpp"

namespace ehatune {

using detail::describe;
using detail::require;

namespace {
constexpr std::array<std::pair<TunedParameter, std::string_view>, 6> kNames{{
    {TunedParameter::kp, "kp"},
    {TunedParameter::ki, "ki"},
    {TunedParameter::kd, "kd"},
    {TunedParameter::lambda, "lambda"},
    {TunedParameter::k_s, "k_s"},
    {TunedParameter::phi, "phi"},
}};

double& slot(ControllerParams& p, TunedParameter parameter) {
  switch (parameter) {
    case TunedParameter::kp:
      return p.gains.kp;
    case TunedParameter::ki:
      return p.gains.ki;
    case TunedParameter::kd:
      return p.gains.kd;
    case TunedParameter::lambda:
      return p.smc.lambda;
    case TunedParameter::k_s:
      return p.smc.k_s;
    case TunedParameter::phi:
      return p.smc.phi;
  }
  return p.gains.kp;
}
}  // namespace

std::string_view to_string(TunedParameter parameter) {
  for (const auto& [p, name] : kNames)
    if (p == parameter) return name;
  return "unknown";
}

std::optional<TunedParameter> tuned_parameter_from_string(std::string_view name) {
  for (const auto& [p, n] : kNames)
    if (n == name) return p;
  return std::nullopt;
}

std::vector<TunedDimension> default_pid_dimensions() {
  return {TunedDimension{TunedParameter::kp, 1.0, 3000.0, false},
          TunedDimension{TunedParameter::ki, 0.0, 1e5, false},
          TunedDimension{TunedParameter::kd, 0.01, 20.0, false}};
}

ParameterMapping::ParameterMapping(std::vector<TunedDimension> dimensions)
    : dimensions_(std::move(dimensions)) {
  require(!dimensions_.empty(), "tuned dimensions", dimensions_.size(), ">= 1");
  for (std::size_t i = 0; i < dimensions_.size(); ++i) {
    const TunedDimension& d = dimensions_[i];
    const std::string name(to_string(d.parameter));
    for (std::size_t j = 0; j < i; ++j) {
      require(dimensions_[j].parameter != d.parameter, "tuned parameter " + name, "repeated",
              "each parameter at most once");
    }
    require(std::isfinite(d.lower) && std::isfinite(d.upper), name + " bounds",
            describe(d.lower) + ".." + describe(d.upper), "finite");
    require(d.lower < d.upper, name + ".upper", d.upper, "> lower = " + describe(d.lower));
    if (d.log_scale) require(d.lower > 0.0, name + ".lower", d.lower, "> 0 with log_scale");
  }
}

SearchBox ParameterMapping::box() const {
  SearchBox box;
  for (const TunedDimension& d : dimensions_) {
    box.lower.push_back(d.log_scale ? std::log10(d.lower) : d.lower);
    box.upper.push_back(d.log_scale ? std::log10(d.upper) : d.upper);
  }
  return box;
}

ControllerParams ParameterMapping::apply(const ControllerParams& base,
                                         std::span<const double> x) const {
  require(x.size() == dimensions_.size(), "candidate size", x.size(), describe(dimensions_.size()));
  ControllerParams p = base;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const TunedDimension& d = dimensions_[i];
    slot(p, d.parameter) = d.log_scale ? std::pow(10.0, x[i]) : x[i];
  }
  return p;
}

std::vector<double> ParameterMapping::coordinates(const ControllerParams& params) const {
  std::vector<double> x;
  ControllerParams copy = params;
  for (const TunedDimension& d : dimensions_) {
    const double v = slot(copy, d.parameter);
    x.push_back(d.log_scale ? std::log10(v) : v);
  }
  return x;
}

}  // namespace ehatune
